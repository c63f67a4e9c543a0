//! A robot as a ROS description package ships it: a xacro file with properties, an argument and
//! a macro from a sibling package found by `$(find PKG)` (fixtures/xacro_ws, a two-package
//! workspace; `p3at.urdf.xacro` expands to robots/p3at.urdf). skidlab runs the `xacro` program
//! itself. Without xacro on the machine these tests check the error that says how to get it,
//! unless `SKIDLAB_REQUIRE_XACRO` is set (as `.ci/run` does, after `pip install xacro`): then a
//! missing xacro fails them.

#[macro_use]
mod common;

use std::path::{Path, PathBuf};

use common::{load_or_panic, quiet};
use skidlab_urdf::{LoadOptions, load_vehicle_with};

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/xacro_ws")
}

fn xacro_file() -> PathBuf {
    fixture().join("p3at_description/urdf/p3at.urdf.xacro")
}

fn p3at_urdf() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/p3at.urdf")
}

/// True if xacro can run here; false (after checking the error that says so) if it cannot and
/// it is not required.
fn xacro_here() -> bool {
    if common::xacro_available() {
        return true;
    }
    assert_urdf_err!(
        load_vehicle_with(&xacro_file(), &quiet()),
        Xacro,
        &["pip install xacro"]
    );
    false
}

#[test]
fn a_xacro_robot_is_the_robot_of_its_expansion() {
    if !xacro_here() {
        return;
    }
    // The sibling package `common_parts` (folder common-parts-main) is found by the <name> of
    // its package.xml in the workspace around the file: no flag is needed.
    let x = load_or_panic(&xacro_file(), &quiet(), "p3at.urdf.xacro");
    let u = load_or_panic(&p3at_urdf(), &quiet(), "p3at.urdf");
    // xacro computes the wheel inertias in floating point where the URDF writes their
    // decimals (0.0028328125): they differ in the last bits only, a relative 1e-15 at most.
    for (what, got, want) in common::param_pairs(&x, &u) {
        assert!(
            (got - want).abs() <= 1e-12 * want.abs(),
            "{what}: xacro {got}, urdf {want}"
        );
    }
    assert!(
        x.source.ends_with("p3at.urdf.xacro [xacro expansion]"),
        "{}",
        x.source
    );
}

#[test]
fn xacro_arguments_reach_the_expansion() {
    if !xacro_here() {
        return;
    }
    let opts = LoadOptions {
        xacro_args: vec![("wheel_mass".into(), "1.5".into())],
        ..quiet()
    };
    let v = load_or_panic(&xacro_file(), &opts, "wheel_mass:=1.5");
    // Chassis 10 kg and four wheels of 1.5 kg.
    assert!((v.params.m() - 16.0).abs() < 1e-12, "{}", v.params.m());
    common::assert_warned(&v, &["not declared"], false);
    // A misspelt argument, which xacro ignores, is warned about with the declared ones.
    let opts = LoadOptions {
        xacro_args: vec![("wheel_mas".into(), "1.5".into())],
        ..quiet()
    };
    let v = load_or_panic(&xacro_file(), &opts, "wheel_mas:=1.5");
    assert!((v.params.m() - 13.0).abs() < 1e-12, "{}", v.params.m());
    common::assert_warned(
        &v,
        &[
            "argument `wheel_mas` is neither declared",
            "declared or used: wheel_mass",
        ],
        true,
    );
}

#[test]
fn a_package_that_is_not_found_names_find_and_where_it_looked() {
    if !xacro_here() {
        return;
    }
    // The description package alone, without its sibling, in a folder of its own.
    let dir = tempfile::tempdir().expect("temp dir");
    let pkg = dir.path().join("p3at_description");
    std::fs::create_dir_all(pkg.join("urdf")).expect("mkdir");
    let src = fixture().join("p3at_description");
    for f in ["package.xml", "urdf/p3at.urdf.xacro"] {
        std::fs::copy(src.join(f), pkg.join(f)).expect("copy");
    }
    let file = pkg.join("urdf/p3at.urdf.xacro");
    let ws = std::fs::canonicalize(dir.path()).expect("canonical");
    assert_urdf_err!(
        load_vehicle_with(&file, &quiet()),
        Xacro,
        &[
            "$(find common_parts)",
            &ws.display().to_string(),
            "--package-path"
        ]
    );
    // Given the folder that holds it, it is found; a relative folder too (from the current
    // folder, the crate's while testing; xacro would read it from the including file's).
    for given in [
        fixture().join("common-parts-main"),
        PathBuf::from("tests/fixtures/xacro_ws/common-parts-main"),
        PathBuf::from("tests/fixtures/xacro_ws"),
    ] {
        let opts = LoadOptions {
            package_paths: vec![given.clone()],
            ..quiet()
        };
        let v = load_or_panic(
            &file,
            &opts,
            &format!("with --package-path {}", given.display()),
        );
        assert!((v.params.m() - 13.0).abs() < 1e-12, "{}", v.params.m());
    }
}

#[test]
fn what_xacro_says_is_kept_as_warnings() {
    if !xacro_here() {
        return;
    }
    let dir = tempfile::tempdir().expect("temp dir");
    let file = dir.path().join("loud.urdf.xacro");
    // Redefining `pi` makes xacro warn on its standard error and still succeed.
    let text = std::fs::read_to_string(xacro_file())
        .expect("fixture")
        .replace(
            r#"<xacro:property name="wheel_radius" value="0.11"/>"#,
            r#"<xacro:property name="wheel_radius" value="0.11"/>
  <xacro:property name="pi" value="3.141592653589793"/>"#,
        )
        .replace(
            "$(find common_parts)",
            &fixture().join("common-parts-main").display().to_string(),
        );
    std::fs::write(&file, text).expect("write");
    let v = load_or_panic(&file, &quiet(), "loud.urdf.xacro");
    assert!(
        v.warnings
            .iter()
            .any(|w| w.message.starts_with("xacro: ") && w.message.contains("pi")),
        "{:?}",
        v.warnings
    );
}

#[test]
fn a_xacro_error_is_xacros_own_message_with_the_file() {
    if !xacro_here() {
        return;
    }
    let dir = tempfile::tempdir().expect("temp dir");
    let file = dir.path().join("broken.urdf.xacro");
    std::fs::write(
        &file,
        r#"<robot name="b" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <link name="base_link"><inertial><mass value="${no_such_property}"/></inertial></link>
</robot>"#,
    )
    .expect("write");
    assert_urdf_err!(
        load_vehicle_with(&file, &quiet()),
        Xacro,
        &["broken.urdf.xacro", "no_such_property"]
    );
}

/// An argument used as `$(arg NAME)` without a `<xacro:arg>` is one xacro takes (the AgileX
/// LIMO's `robot_namespace`): given, no warning (it was "not declared ... so xacro ignores
/// it; declared: " with an empty list); not given, xacro's error gets the flag that gives it.
#[test]
fn an_argument_used_but_not_declared_is_one_xacro_takes() {
    if !xacro_here() {
        return;
    }
    let dir = tempfile::tempdir().expect("temp dir");
    let file = dir.path().join("ns.urdf.xacro");
    let text = std::fs::read_to_string(p3at_urdf())
        .expect("p3at")
        .replacen(
            "<robot name=\"",
            "<robot xmlns:xacro=\"http://www.ros.org/wiki/xacro\" name=\"$(arg ns)",
            1,
        );
    std::fs::write(&file, text).expect("write");
    let opts = LoadOptions {
        xacro_args: vec![("ns".into(), "p3at_".into())],
        ..quiet()
    };
    let v = load_or_panic(&file, &opts, "ns:=p3at_");
    assert!(v.name.starts_with("p3at_"), "{}", v.name);
    common::assert_warned(&v, &["argument `ns`"], false);
    assert_urdf_err!(
        load_vehicle_with(&file, &quiet()),
        Xacro,
        &["give it with --xacro-arg ns:=VALUE"]
    );
}

/// A plain URDF that xacro wrote keeps its comments, some holding `<xacro:...>`: it is still
/// plain (it was taken for xacro, refused without the program, and its line numbers pointed
/// into xacro's output).
#[test]
fn a_xacro_element_in_a_comment_is_not_xacro() {
    let text = std::fs::read_to_string(p3at_urdf()).expect("p3at");
    let commented = text.replacen(
        "<link ",
        "<!-- old: <xacro:property name=\"track\" value=\"0.475\"/> -->\n  <link ",
        1,
    );
    assert!(!skidlab_urdf::xacro::is_xacro(
        std::path::Path::new("r.urdf"),
        &commented
    ));
    let real = text.replacen(
        "<link ",
        "<xacro:property name=\"t\" value=\"1\"/>\n  <link ",
        1,
    );
    assert!(skidlab_urdf::xacro::is_xacro(
        std::path::Path::new("r.urdf"),
        &real
    ));
}

#[test]
fn xacro_arguments_on_a_plain_urdf_are_warned_about() {
    let opts = LoadOptions {
        xacro_args: vec![("wheel_mass".into(), "1.5".into())],
        ..quiet()
    };
    let v = load_or_panic(&p3at_urdf(), &opts, "p3at.urdf");
    assert!(
        v.warnings.iter().any(|w| w
            .message
            .contains("xacro arguments [\"wheel_mass\"] ignored")),
        "{:?}",
        v.warnings
    );
    assert!((v.params.m() - 13.0).abs() < 1e-12);
}
