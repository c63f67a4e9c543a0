//! What the controller is told: the handshake's content, as a Python controller reads it.

mod common;

use common::*;
use skidlab_exec::Handshake;
use skidlab_exec::json::{self, Value};

/// Numbers compared by their bits, everything else structurally.
fn same(a: &Value, b: &Value) -> bool {
    match (a, b) {
        (Value::Num(x), Value::Num(y)) => x.to_bits() == y.to_bits(),
        (Value::Arr(x), Value::Arr(y)) => {
            x.len() == y.len() && x.iter().zip(y).all(|(p, q)| same(p, q))
        }
        (Value::Obj(x), Value::Obj(y)) => {
            x.len() == y.len()
                && x.iter()
                    .zip(y)
                    .all(|((kp, p), (kq, q))| kp == kq && same(p, q))
        }
        _ => a == b,
    }
}

#[test]
fn the_handshake_reaches_python_exactly() {
    let dir = temp_dir("hs");
    let path = dir.join("handshake.json");
    let h = handshake(100.0);
    let (cfg, _) = captured(&fixture(&format!("echo 0 '{}'", path.display())));
    let ctl = spawn(&cfg, &h).expect("spawn");
    assert_eq!(ctl.ready().name.as_deref(), Some("fixture"));
    assert_eq!(ctl.channel_names(), vec!["k_echo".to_string()]);
    drop(ctl);
    let echoed = std::fs::read_to_string(&path).expect("echoed handshake");
    let _ = std::fs::remove_dir_all(&dir);

    // Python read every number to the bit (it re-encodes with repr, the shortest round trip).
    let sent = json::parse(&h.to_json()).expect("valid JSON");
    let back = json::parse(echoed.trim_end()).expect("valid JSON");
    assert!(same(&sent, &back), "sent {}\nechoed {echoed}", h.to_json());
    assert_eq!(Handshake::from_json(echoed.trim_end()), Ok(h.clone()));

    // The content of protocol version 1.
    let get = |path: &[&str]| {
        let mut v = &sent;
        for p in path {
            v = v.get(p).unwrap_or_else(|| panic!("missing {path:?}"));
        }
        v.clone()
    };
    let num = |path: &[&str]| get(path).as_f64().expect("number");
    assert_eq!(get(&["type"]).as_str(), Some("handshake"));
    assert_eq!(get(&["protocol"]).as_str(), Some("skidlab-controller"));
    assert_eq!(num(&["version"]), 1.0);
    assert_eq!(num(&["sample_period_s"]), 1e-3);
    assert_eq!(num(&["duration_s"]), 100.0);
    assert_eq!(num(&["n_samples"]), 100_001.0);
    assert_eq!(num(&["seed"]), 7.0);
    assert_eq!(num(&["vehicle", "mass_kg"]), 13.0);
    assert_eq!(num(&["vehicle", "yaw_inertia_kgm2"]), 0.3948);
    assert_eq!(num(&["vehicle", "l_front_m"]), 0.12);
    assert_eq!(num(&["vehicle", "l_rear_m"]), 0.14);
    assert_eq!(num(&["vehicle", "half_track_m"]), 0.2);
    assert_eq!(num(&["vehicle", "wheel_radius_m"]), 0.11);
    assert_eq!(num(&["d0_m"]), 0.06);
    assert_eq!(num(&["torque_limit_nm"]), 20.0);
    assert_eq!(num(&["gravity_m_s2"]), 9.81);
    // The belief (μ 0.72), not the true terrain (0.8): the controller never sees the plant.
    assert_eq!(num(&["terrain_belief", "mu"]), 0.72);
    assert_eq!(num(&["terrain_belief", "f_r"]), 0.015);
    assert_eq!(num(&["terrain_belief", "eps_sgn_m_s"]), 1e-3);
    assert_eq!(get(&["trajectory", "kind"]).as_str(), Some("circle"));
    assert_eq!(num(&["trajectory", "radius_m"]), 2.0);
    assert_eq!(num(&["trajectory", "omega_rad_s"]), 0.2);
    let Value::Obj(top) = &sent else {
        panic!("object")
    };
    let keys: Vec<&str> = top.iter().map(|(k, _)| k.as_str()).collect();
    assert_eq!(
        keys,
        [
            "type",
            "protocol",
            "version",
            "scenario",
            "sample_period_s",
            "duration_s",
            "n_samples",
            "seed",
            "vehicle",
            "d0_m",
            "torque_limit_nm",
            "gravity_m_s2",
            "terrain_belief",
            "trajectory"
        ]
    );
    // n_samples counts as the loop does: floor(duration / T_s) + 1.
    let (out, _) = run_loop(
        PlantKind::Reduced,
        &mut skidlab_exec::PdOnD::from_handshake(&handshake(0.25), Default::default()),
        0.25,
        &|| None,
    );
    assert_eq!(out.samples, Handshake::samples_of(0.25, TS));
}
