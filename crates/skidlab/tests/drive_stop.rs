//! Issue 19: `drive` whose open-loop torques spin the wheels up stops with one line for people
//! (plant, time, reason), not the debug dump of the plant's state.

mod common;

/// τ = (1, 5) N m on asphalt spins the P3-AT's right wheels past the envelope's rim speed of
/// 100 m/s at t = 2.435 s (measured); the message names the plant, the time and the reason.
#[test]
fn a_drive_that_leaves_the_envelope_says_so_in_one_line() {
    let (code, out, err) =
        common::skidlab_out(&common::drive_args(&["--torque", "1,5", "--duration", "4"]));
    assert_eq!(code, 1, "{out}{err}");
    assert!(
        err.contains("plant `rapier` stopped at t = 2.435 s: wheel rim speed"),
        "{err}"
    );
    assert!(
        !err.contains("PlantTruth") && !err.contains("Some(["),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");
}
