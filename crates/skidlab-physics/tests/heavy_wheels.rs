//! Heavy wheels on a chassis of little inertia (the Rover Robotics Mega of
//! roverrobotics_ros2: a 41 kg chassis on four 15.5 kg wheels whose axle inertia is twice
//! their diameter inertia). Isotropic wheels take their difference to the URDF inertia
//! (here 4 × 0.0616 kg m² about roll and yaw) from the chassis only where the chassis stays a
//! rigid body a mass can be; the Mega's would not (principal inertias 0.0059, 0.043 and
//! 0.40 kg m²: 0.0059 + 0.043 < 0.40), nor this test's (the Mega's chassis link alone,
//! ixx 0.0545 − 0.2464 < 0). With the transfer, rapier spun a wheel past 100 m/s with no
//! torque applied while the vehicle settled (checked by forcing it); the chassis keeps its own
//! inertia and the vehicle carries the wheels' gain.

mod common;

use skidlab_core::{Plant, WheelTorques};
use skidlab_physics::{PlanarPose, RapierOptions, RapierPlant};

/// The Mega's wheel masses and inertias on cylinder wheels (radius 0.2621 m) at (±0.3, ±0.3)
/// m, under a 41 kg box chassis of inertia `chassis` (ixx, iyy, izz) [kg m²].
fn heavy_wheels(chassis: [f64; 3]) -> String {
    let [ixx, iyy, izz] = chassis;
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
    <inertial><mass value="41"/><inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial>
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
    // The Mega's chassis link.
    let text = heavy_wheels([0.0545, 0.1473, 0.2018]);
    let (_, v) = skidlab_urdf::parse_vehicle(&text, "heavy.urdf").expect("loads");
    let mut p = RapierPlant::from_vehicle(
        &v,
        common::uniform(0.8, 0.02),
        PlanarPose::new(0.0, 0.0, 0.0),
        RapierOptions::default(),
    )
    .expect("settles with the chassis' own inertia (blew up with the transfer)");
    // Each wheel gains 0.1233 − 0.0617 kg m² about its roll and yaw axes: four of them.
    let gain = p.inertia_gain_kgm2().expect("the chassis kept its own");
    let want = 4.0 * (0.1233 - 0.0617);
    for (got, want) in gain.iter().zip([want, 0.0, want]) {
        assert!((got - want).abs() < 1e-9, "{gain:?}");
    }
    // 2 s of 20 N m a side from rest on μ = 0.8: the no-slip acceleration is
    // (2 τ / R − f_r m g) / (m + 4 I_axle / R²) with m = 102.9 kg, I_axle = 0.1233 kg m²:
    // (152.6 − 20.2) N / 110.1 kg = 1.20 m/s², 2.405 m in 2 s. Measured 2.410 m (+0.2 %);
    // bound 2 %.
    let p_v = &v.params;
    let (r, m, g) = (p_v.r(), p_v.m(), skidlab_core::GRAVITY_M_S2);
    let i_axle = 0.1233;
    let a = (2.0 * 20.0 / r - 0.02 * m * g) / (m + 4.0 * i_axle / (r * r));
    let want = 0.5 * a * 2.0 * 2.0;
    let tau = WheelTorques::new(20.0, 20.0);
    for _ in 0..200 {
        p.advance(&tau, 0.01).expect("drives");
    }
    let t = p.truth();
    println!("x {} m, predicted {want} m", t.x_m);
    assert!(
        (t.x_m - want).abs() < 0.02 * want,
        "{t:?}, predicted x {want} m"
    );
    assert!(t.y_m.abs() < 0.01 * t.x_m, "{t:?}");
}

#[test]
fn the_repository_robots_keep_their_inertia_tensor() {
    // Their chassis give the wheels their difference and stay realizable (triangle slack
    // 0.033 and 0.32 kg m²): the vehicle's tensor is the URDF's.
    for name in ["p3at", "husky"] {
        let p = common::plant(name, common::uniform(0.8, 0.02), RapierOptions::default());
        assert_eq!(p.inertia_gain_kgm2(), None, "{name}");
    }
}
