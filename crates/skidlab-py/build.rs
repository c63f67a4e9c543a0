//! Embeds the repository's scenarios and robots into the extension module, so that an installed
//! package can run `skidlab.run("paper-circle")` and the Gymnasium environment without a
//! checkout (`src/data.rs` writes them out once per process, in the same layout).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn files(dir: &Path, exts: &[&str]) -> Vec<PathBuf> {
    println!("cargo:rerun-if-changed={}", dir.display());
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| {
                    p.extension()
                        .is_some_and(|e| exts.iter().any(|x| e.eq_ignore_ascii_case(x)))
                })
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

fn main() {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap_or_default());
    let root = manifest.join("../..");
    let mut src = String::from(
        "/// (relative path, contents) of the embedded data files.\npub static FILES: &[(&str, &[u8])] = &[\n",
    );
    // The scenarios, their robots, and the ground files a scenario reads (`scenarios/data/`:
    // heightfields and rasters, after the scenarios so that their folder exists).
    for (sub, exts) in [
        ("scenarios", &["toml"][..]),
        ("robots", &["urdf"][..]),
        ("scenarios/data", &["tif", "tiff", "asc", "png", "csv"][..]),
    ] {
        for p in files(&root.join(sub), exts) {
            let name = p.file_name().and_then(|n| n.to_str()).unwrap_or_default();
            println!("cargo:rerun-if-changed={}", p.display());
            let abs = p.canonicalize().unwrap_or(p.clone());
            let _ = writeln!(
                src,
                "    ({:?}, include_bytes!({:?})),",
                format!("{sub}/{name}"),
                abs.display().to_string()
            );
        }
    }
    src.push_str("];\n");
    let out = PathBuf::from(std::env::var("OUT_DIR").unwrap_or_default()).join("embedded.rs");
    if let Err(e) = std::fs::write(&out, src) {
        panic!("cannot write {}: {e}", out.display());
    }
}
