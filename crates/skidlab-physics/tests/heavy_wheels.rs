//! Heavy wheels on a chassis of little inertia (the Rover Robotics Mega of
//! roverrobotics_ros2: a 41 kg chassis with izz 0.2 kg m² on four 15.5 kg wheels). Isotropic
//! wheels take their difference to the URDF inertia from the chassis only where it keeps half
//! of its smallest principal inertia; here it would have kept nothing (izz 0.2018 − 0.2464 < 0:
//! rapier spun a wheel past 100 m/s with no torque applied while the vehicle settled, and still
//! blew up keeping half), so the chassis keeps its own and the vehicle carries the gain.

mod common;

use skidlab_core::{Plant, WheelTorques};
use skidlab_physics::{PlanarPose, RapierOptions, RapierPlant, isotropic_wheels_gain_kgm2};

/// The Mega's masses and inertias on a box chassis and cylinder wheels (radius 0.2621 m).
fn heavy_wheels() -> String {
    let wheel = |name: &str, x: f64, y: f64| {
        format!(
            r#"  <link name="{name}_link">
    <inertial><mass value="15.484274"/><inertia ixx="0.0617" ixy="0" ixz="0" iyy="0.1233" iyz="0" izz="0.0617"/></inertial>
    <collision><origin rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.2621" length="0.15"/></geometry></collision>
  </link>
  <joint name="{name}_joint" type="continuous">
    <parent link="base_link"/><child link="{name}_link"/>
    <origin xyz="{x} {y} 0"/><axis xyz="0 1 0"/>
  </joint>
"#
        )
    };
    format!(
        r#"<robot name="heavy_wheels">
  <link name="base_link">
    <inertial><mass value="41"/><inertia ixx="0.0545" ixy="0" ixz="0" iyy="0.1473" iyz="0" izz="0.2018"/></inertial>
    <collision><origin xyz="0 0 0.1"/><geometry><box size="0.6 0.4 0.16"/></geometry></collision>
  </link>
{}{}{}{}</robot>
"#,
        wheel("front_left", 0.3, 0.3),
        wheel("front_right", 0.3, -0.3),
        wheel("rear_left", -0.3, 0.3),
        wheel("rear_right", -0.3, -0.3)
    )
}

#[test]
fn heavy_wheels_leave_the_chassis_its_inertia_and_the_vehicle_settles_and_drives() {
    let (_, v) = skidlab_urdf::parse_vehicle(&heavy_wheels(), "heavy.urdf").expect("loads");
    // Each wheel gains 0.1233 − 0.0617 kg m² about its roll and yaw axes: four of them.
    let gain = isotropic_wheels_gain_kgm2(&v).expect("the chassis would be starved");
    let want = 4.0 * (0.1233 - 0.0617);
    for (got, want) in gain.iter().zip([want, 0.0, want]) {
        assert!((got - want).abs() < 1e-9, "{gain:?}");
    }
    let mut p = RapierPlant::from_vehicle(
        &v,
        common::uniform(0.8, 0.02),
        PlanarPose::new(0.0, 0.0, 0.0),
        RapierOptions::default(),
    )
    .expect("settles (blew up while settling when the chassis gave its inertia away)");
    // 2 s of 20 N m a side: about 0.27 m/s² of drive force on 103 kg (less rolling
    // resistance), straight ahead.
    let tau = WheelTorques::new(20.0, 20.0);
    for _ in 0..200 {
        p.advance(&tau, 0.01).expect("drives");
    }
    let t = p.truth();
    assert!(t.x_m > 0.2 && t.y_m.abs() < 0.01 * t.x_m, "{t:?}");
}

#[test]
fn the_repository_robots_keep_their_inertia_tensor() {
    // Their chassis keep 92 % (P3-AT, Husky) of their smallest principal inertia: the
    // wheels' difference comes out of the chassis and the vehicle's tensor is the URDF's.
    for name in ["p3at", "husky"] {
        let (_, v) = skidlab_urdf::load_vehicle(&common::robot(name)).expect("loads");
        assert_eq!(isotropic_wheels_gain_kgm2(&v), None, "{name}");
    }
}
