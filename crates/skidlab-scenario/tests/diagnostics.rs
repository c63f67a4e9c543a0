//! Diagnostics name file, line and column, and never panic on odd text.

use std::path::Path;

use skidlab_scenario::Scenario;

/// Regression (found by tests/fuzz_properties.rs): a parser span inside a 4-byte character made
/// the renderer panic.
#[test]
fn span_inside_a_multibyte_character_renders() {
    let text = "[controller]\u{e883a}names = [\"adaptive\"]\n".to_string();
    let e = Scenario::parse(Path::new("odd.toml"), text).expect_err("not valid TOML");
    assert!(e.to_string().contains("odd.toml:1:"), "{e}");
}

#[test]
fn errors_point_at_line_and_column_of_the_key() {
    let text = "[vehicle]\nrobot = \"nope.urdf\"\n[trajectory]\nkind = \"circle\"\nradius_m = -2.0\nomega_rad_s = 0.2\n".to_string();
    let e = Scenario::parse(Path::new("bad.toml"), text.clone()).expect_err("invalid");
    let s = e.to_string();
    assert!(s.contains("bad.toml:5:12"), "{s}");
    assert!(s.contains("trajectory.radius_m = -2"), "{s}");
    assert_eq!(e.diagnostics.len(), 1);
    // The missing robot file is not one of the scenario's own checks (a run given `--robot`
    // never reads it); asked for, it points at its key.
    let fixed = text.replace("radius_m = -2.0", "radius_m = 2.0");
    let sc = Scenario::parse(Path::new("bad.toml"), fixed).expect("valid but for the file");
    let s = sc.robot_file_problem().expect("no such file").to_string();
    assert!(
        s.contains("bad.toml:2:9") && s.contains("no such file"),
        "{s}"
    );
}

/// serde points a wrong value inside an internally tagged table (`[terrain.ground]`) at the
/// table's header; the diagnostic names the key whose value the message quotes and points at
/// that value. Two keys with the quoted value leave the header (no guess).
#[test]
fn a_wrong_value_in_the_ground_table_points_at_its_key() {
    let base = "[vehicle]\nrobot = \"r.urdf\"\n[terrain.ground]\nkind = \"rough\"\nrms_height_m = 0.01\ncorrelation_length_m = 3.0\n";
    let text = format!("{base}seed = -1\n");
    let s = Scenario::parse(Path::new("g.toml"), text)
        .expect_err("negative seed")
        .to_string();
    assert!(
        s.contains("terrain.ground.seed: invalid value: integer `-1`") && s.contains("g.toml:7:8"),
        "{s}"
    );
    let text = format!("{base}seed = -1\ncell_m = -1\n");
    let s = Scenario::parse(Path::new("g.toml"), text)
        .expect_err("negative seed")
        .to_string();
    assert!(
        s.contains("g.toml:3:1") && !s.contains("terrain.ground.seed:"),
        "{s}"
    );
}

/// More of serde's and toml's messages inside `[terrain.ground]` name the key and point at its
/// value (probe, 2026-12-23: they pointed at the table's header and named no field), and a
/// duplicated table is named.
#[test]
fn type_and_length_errors_in_the_ground_table_and_duplicates_are_named() {
    let base = "[vehicle]\nrobot = \"r.urdf\"\n[terrain.ground]\nkind = \"ramp\"\nheight_m = 0.2\n";
    let s = Scenario::parse(Path::new("g.toml"), format!("{base}angle_deg = \"10\"\n"))
        .expect_err("a string angle")
        .to_string();
    assert!(
        s.contains("terrain.ground.angle_deg: invalid type: string \"10\"")
            && s.contains("g.toml:6:13"),
        "{s}"
    );
    let s = Scenario::parse(
        Path::new("g.toml"),
        format!("{base}angle_deg = 10.0\nedge_m = [1.0, 2.0, 3.0]\n"),
    )
    .expect_err("three coordinates")
    .to_string();
    assert!(
        s.contains("terrain.ground.edge_m: invalid length 3") && s.contains("g.toml:7:10"),
        "{s}"
    );
    let s = Scenario::parse(
        Path::new("g.toml"),
        format!("{base}angle_deg = 10.0\n[terrain.ground]\nkind = \"plane\"\n"),
    )
    .expect_err("two ground tables")
    .to_string();
    assert!(s.contains("duplicate key `ground`"), "{s}");
}

/// `physics.side_coupling` is a typed kind like `physics.wheel_contact`: `none` (also when left
/// out) or `chain`; another value is refused at its line and column with the valid names.
#[test]
fn side_coupling_names_are_typed() {
    use skidlab_core::SideCoupling;
    let base = "[vehicle]\nrobot = \"r.urdf\"\n[trajectory]\nkind = \"circle\"\nradius_m = 2.0\nomega_rad_s = 0.2\n[physics]\n";
    let read = |extra: &str| Scenario::parse(Path::new("p.toml"), format!("{base}{extra}"));
    let sc = read("").expect("no key");
    assert_eq!(sc.spec.physics.side_coupling, None);
    for (name, kind) in [("none", SideCoupling::None), ("chain", SideCoupling::Chain)] {
        let sc = read(&format!("side_coupling = \"{name}\"\n")).expect(name);
        assert_eq!(sc.spec.physics.side_coupling, Some(kind));
    }
    let s = read("side_coupling = \"belt\"\n")
        .expect_err("unknown")
        .to_string();
    assert!(
        s.contains("p.toml:8:17")
            && s.contains("unknown variant `belt`, expected `none` or `chain`"),
        "{s}"
    );
    assert_eq!(
        "belt"
            .parse::<SideCoupling>()
            .expect_err("unknown")
            .to_string(),
        "unknown side coupling `belt`: expected one of none, chain"
    );
    // Only a string names a kind: a number, or a table that serde's derived enum reading took
    // as the variant (probe: `side_coupling = { chain = {} }` ran chained), is refused with
    // the valid names.
    for (value, what) in [("1", "integer `1`"), ("{ chain = {} }", "map")] {
        let s = read(&format!("side_coupling = {value}\n"))
            .expect_err(value)
            .to_string();
        assert!(
            s.contains("p.toml:8:17")
                && s.contains(&format!(
                    "invalid type: {what}, expected a side coupling name, one of `none`, `chain`"
                )),
            "{s}"
        );
    }
}
