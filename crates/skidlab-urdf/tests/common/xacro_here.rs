/// True if the `xacro` program can run here. False if it cannot: the caller then checks the
/// error that says how to get it, unless `SKIDLAB_REQUIRE_XACRO` is set (as `.ci/run` does,
/// after `pip install xacro`), which fails the test. Shared by the tests of the reader and of
/// the `skidlab` binary.
pub fn xacro_available() -> bool {
    if skidlab_urdf::xacro::program().is_some() {
        return true;
    }
    assert!(
        std::env::var_os("SKIDLAB_REQUIRE_XACRO").is_none(),
        "SKIDLAB_REQUIRE_XACRO is set but no xacro program is on PATH (pip install xacro)"
    );
    eprintln!("xacro is not installed: checking the error that says so instead");
    false
}
