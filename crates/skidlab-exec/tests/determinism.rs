//! Same scenario, same controller → same bytes: the lines on the pipe and the torques of two
//! closed-loop runs with the Python PD are identical.

mod common;

use common::*;

fn run_once(tag: &str, dir: &std::path::Path) -> (Vec<u8>, Vec<(u64, u64)>) {
    let h = handshake(1.0);
    let path = dir.join(format!("transcript-{tag}.txt"));
    let (mut cfg, _) = captured(&python_pd());
    cfg.transcript = Some(path.clone());
    let mut ctl = spawn(&cfg, &h).expect("spawn");
    let probe = ctl.failure_probe();
    let (out, rec) = run_loop(PlantKind::Planar, &mut ctl, 1.0, &|| probe.get());
    assert!(out.error.is_none(), "{:?}", out.error);
    drop(ctl);
    let bytes = std::fs::read(&path).expect("transcript");
    let tau = rec
        .tau
        .iter()
        .map(|t| (t.tau_l_nm.to_bits(), t.tau_r_nm.to_bits()))
        .collect();
    (bytes, tau)
}

#[test]
fn two_runs_give_the_same_bytes() {
    let dir = temp_dir("det");
    let (a, ta) = run_once("a", &dir);
    let (b, tb) = run_once("b", &dir);
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(ta, tb);
    assert!(a == b, "transcripts differ");
    let text = String::from_utf8(a).expect("UTF-8");
    let lines: Vec<&str> = text.lines().collect();
    // handshake, ready, 1001 × (sample, reply), end.
    assert_eq!(lines.len(), 2 + 2 * 1001 + 1);
    assert!(lines[0].starts_with("> {\"type\":\"handshake\""));
    assert!(lines[1].starts_with("< {\"type\":\"ready\""));
    assert!(lines[2].starts_with("> {\"type\":\"sample\",\"k\":0,\"t_s\":0.0,"));
    assert!(
        lines[3].starts_with("< {\"k\":0,\"tau_l_nm\":"),
        "{}",
        lines[3]
    );
    assert_eq!(lines[lines.len() - 1], "> {\"type\":\"end\"}");
}
