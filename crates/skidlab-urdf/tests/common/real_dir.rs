/// `../shared/robots-real/` next to the project (the manufacturers' and communities' URDFs),
/// or `None`, with a message, when it is absent. Shared by the tests of the reader and of the
/// `skidlab` binary (both crates sit in `crates/`).
pub fn real_dir() -> Option<std::path::PathBuf> {
    let d = std::path::PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/robots-real"
    ));
    if d.is_dir() {
        Some(d)
    } else {
        eprintln!(
            "skipped: {} is absent (the real-robot URDFs are test data outside the project)",
            d.display()
        );
        None
    }
}
