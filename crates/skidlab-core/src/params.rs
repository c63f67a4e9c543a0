//! Immutable model parameters (spec sec. 1): the vehicle, built once from the URDF, and the
//! terrain, from the scenario.

use serde::Serialize;

/// Standard gravity used by every plant, analytic and physics alike [m/s²].
pub const GRAVITY_M_S2: f64 = 9.81;

/// The four wheels, in the order used by every per-wheel array of skidlab.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum WheelId {
    /// Front left.
    FrontLeft,
    /// Front right.
    FrontRight,
    /// Rear left.
    RearLeft,
    /// Rear right.
    RearRight,
}

impl WheelId {
    /// All wheels in array order (FL, FR, RL, RR).
    pub const ALL: [WheelId; 4] = [
        WheelId::FrontLeft,
        WheelId::FrontRight,
        WheelId::RearLeft,
        WheelId::RearRight,
    ];

    /// Short label (`fl`, `fr`, `rl`, `rr`) used in CSV and JSON keys.
    pub fn label(self) -> &'static str {
        match self {
            WheelId::FrontLeft => "fl",
            WheelId::FrontRight => "fr",
            WheelId::RearLeft => "rl",
            WheelId::RearRight => "rr",
        }
    }

    /// True for the two left wheels (driven by τ_L).
    pub fn is_left(self) -> bool {
        matches!(self, WheelId::FrontLeft | WheelId::RearLeft)
    }

    /// True for the two front wheels.
    pub fn is_front(self) -> bool {
        matches!(self, WheelId::FrontLeft | WheelId::FrontRight)
    }
}

/// A parameter that is not physically meaningful.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ParamError {
    /// A value that must be finite and strictly positive is not.
    #[error("{name} = {value} must be finite and > 0")]
    NotPositive {
        /// Field name, with unit.
        name: &'static str,
        /// Offending value.
        value: f64,
    },
    /// A value that must be finite and non-negative is not.
    #[error("{name} = {value} must be finite and >= 0")]
    Negative {
        /// Field name, with unit.
        name: &'static str,
        /// Offending value.
        value: f64,
    },
    /// A value outside its range.
    #[error("{name} = {value} must be {rule}")]
    Invalid {
        /// Field name, with unit.
        name: &'static str,
        /// Offending value.
        value: f64,
        /// The rule it breaks.
        rule: &'static str,
    },
}

fn positive(name: &'static str, value: f64) -> Result<f64, ParamError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(ParamError::NotPositive { name, value })
    }
}

fn non_negative(name: &'static str, value: f64) -> Result<f64, ParamError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(ParamError::Negative { name, value })
    }
}

/// Largest wheel radius override accepted [m] (the largest wheels of field robots are under
/// 1 m; a bigger value is a unit mistake).
pub const MAX_WHEEL_RADIUS_M: f64 = 10.0;

/// Vehicle parameters of the Caracciolo model (spec sec. 1 table), derived once from the URDF
/// and shared by every plant and controller. Fields are private: build with [`VehicleParams::new`],
/// which rejects non-physical values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct VehicleParams {
    mass_kg: f64,
    yaw_inertia_kgm2: f64,
    l_front_m: f64,
    l_rear_m: f64,
    half_track_m: f64,
    wheel_radius_m: f64,
}

impl VehicleParams {
    /// Builds the parameters: m [kg], I [kg m²] about the CoM z axis, l_f and l_r [m] (front axle
    /// ahead of, rear axle behind the CoM), c [m] half track, R [m] wheel radius. All > 0.
    pub fn new(
        mass_kg: f64,
        yaw_inertia_kgm2: f64,
        l_front_m: f64,
        l_rear_m: f64,
        half_track_m: f64,
        wheel_radius_m: f64,
    ) -> Result<Self, ParamError> {
        Ok(Self {
            mass_kg: positive("mass_kg", mass_kg)?,
            yaw_inertia_kgm2: positive("yaw_inertia_kgm2", yaw_inertia_kgm2)?,
            l_front_m: positive("l_front_m", l_front_m)?,
            l_rear_m: positive("l_rear_m", l_rear_m)?,
            half_track_m: positive("half_track_m", half_track_m)?,
            wheel_radius_m: positive("wheel_radius_m", wheel_radius_m)?,
        })
    }

    /// m: total mass [kg].
    pub fn m(&self) -> f64 {
        self.mass_kg
    }
    /// I: yaw inertia about the CoM [kg m²].
    pub fn i(&self) -> f64 {
        self.yaw_inertia_kgm2
    }
    /// l_f: front axle ahead of the CoM [m].
    pub fn l_f(&self) -> f64 {
        self.l_front_m
    }
    /// l_r: rear axle behind the CoM [m].
    pub fn l_r(&self) -> f64 {
        self.l_rear_m
    }
    /// c: half track [m].
    pub fn c(&self) -> f64 {
        self.half_track_m
    }
    /// R: wheel radius [m].
    pub fn r(&self) -> f64 {
        self.wheel_radius_m
    }

    /// Body-frame contact position (x_i, y_i) of a wheel [m] (spec sec. 1).
    pub fn wheel_xy_m(&self, w: WheelId) -> (f64, f64) {
        let x = if w.is_front() {
            self.l_front_m
        } else {
            -self.l_rear_m
        };
        let y = if w.is_left() {
            self.half_track_m
        } else {
            -self.half_track_m
        };
        (x, y)
    }

    /// Static normal load N_i of each wheel [N] in [`WheelId::ALL`] order (spec sec. 1):
    /// N_front = m g l_r / (2 (l_f + l_r)), N_rear = m g l_f / (2 (l_f + l_r)).
    pub fn static_loads_n(&self) -> [f64; 4] {
        let w = self.mass_kg * GRAVITY_M_S2 / (2.0 * (self.l_front_m + self.l_rear_m));
        WheelId::ALL.map(|id| {
            if id.is_front() {
                w * self.l_rear_m
            } else {
                w * self.l_front_m
            }
        })
    }
}

/// Terrain parameters seen by the analytic plants (spec sec. 1-2): lateral Coulomb coefficient
/// μ, rolling-resistance coefficient f_r, and the regularisation speed ε of sgn.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TerrainParams {
    /// μ: lateral Coulomb friction coefficient [-].
    pub mu: f64,
    /// f_r: rolling-resistance coefficient [-].
    pub f_r: f64,
    /// ε: regularisation speed of sgn in the friction terms [m/s] (spec sec. 2).
    pub eps_sgn_m_s: f64,
    /// The ground's slope as the analytic model sees it ([`Slope::FLAT`] unless set; spec
    /// sec. 2b): the planar model adds its in-plane gravity and carries the loads on cos α.
    pub slope: Slope,
}

/// A ground plane tilted by `angle_rad` whose steepest ascent points along `uphill_rad`
/// (measured in the plane's own x-y frame from +x, counter-clockwise). Poses, velocities and
/// the reference live in the plane's frame; gravity has an in-plane part
/// −g sin α (cos ψ, sin ψ) and a normal part −g cos α (spec sec. 2b).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Slope {
    /// Slope angle α [rad], in [0, π/4].
    pub angle_rad: f64,
    /// Direction ψ of steepest ascent in the plane [rad].
    pub uphill_rad: f64,
    /// h: height of the CoM above the ground [m], where the in-plane gravity acts. With
    /// h > 0 the planar model shifts load downhill quasi-statically (spec sec. 2b,
    /// [`Slope::load_transfer_n`]); 0 carries the static loads on cos α only.
    pub com_height_m: f64,
}

impl Slope {
    /// Level ground.
    pub const FLAT: Slope = Slope {
        angle_rad: 0.0,
        uphill_rad: 0.0,
        com_height_m: 0.0,
    };

    /// A slope; α must be finite and in [0, π/4] (45°), ψ finite.
    pub fn new(angle_rad: f64, uphill_rad: f64) -> Result<Self, ParamError> {
        if !(angle_rad.is_finite() && (0.0..=std::f64::consts::FRAC_PI_4).contains(&angle_rad)) {
            return Err(ParamError::Invalid {
                name: "slope angle_rad",
                value: angle_rad,
                rule: "finite and in [0, pi/4]",
            });
        }
        if !uphill_rad.is_finite() {
            return Err(ParamError::Invalid {
                name: "slope uphill_rad",
                value: uphill_rad,
                rule: "finite",
            });
        }
        Ok(Self {
            angle_rad,
            uphill_rad,
            com_height_m: 0.0,
        })
    }

    /// The same slope with the quasi-static load transfer of a CoM `h_m` above the ground
    /// (finite, >= 0).
    pub fn with_com_height(self, h_m: f64) -> Result<Self, ParamError> {
        Ok(Self {
            com_height_m: non_negative("slope com_height_m", h_m)?,
            ..self
        })
    }

    /// Quasi-static load transfer at heading θ (spec sec. 2b) [N]: the load the front axle
    /// gains from the rear, ΔN_front = m g_bx h / (l_f + l_r), and the left side from the right,
    /// ΔN_left = m g_by h / (2 c), where g_b = R(θ)ᵀ g_plane is the in-plane gravity in the
    /// body frame. They come from the pitch and roll moment balance of the in-plane gravity
    /// m g_b acting at the CoM height h about the contact plane (the normal part does not
    /// change the sums). Zero on level ground or with h = 0.
    pub fn load_transfer_n(&self, p: &VehicleParams, theta_rad: f64) -> (f64, f64) {
        if self.is_flat() || self.com_height_m == 0.0 {
            return (0.0, 0.0);
        }
        let [gbx, gby] = self.body_gravity_m_s2(theta_rad);
        let mh = p.m() * self.com_height_m;
        (mh * gbx / (p.l_f() + p.l_r()), mh * gby / (2.0 * p.c()))
    }

    /// The normal load of each wheel as the slope model sees it at heading θ [N], in
    /// [`WheelId::ALL`] order: the static loads on cos α, plus half the axle transfer on each
    /// front wheel (minus on each rear one) and half the side transfer on each left wheel
    /// (minus on each right one) of [`Slope::load_transfer_n`]. A wheel whose load would be
    /// negative (lifting off) is held at 0.
    pub fn wheel_loads_n(&self, p: &VehicleParams, theta_rad: f64) -> [f64; 4] {
        let (d_front, d_left) = self.load_transfer_n(p, theta_rad);
        let cos_a = self.normal_scale();
        let stat = p.static_loads_n();
        let mut out = [0.0; 4];
        for (k, id) in WheelId::ALL.iter().enumerate() {
            let sx = if id.is_front() { 0.5 } else { -0.5 };
            let sy = if id.is_left() { 0.5 } else { -0.5 };
            out[k] = (stat[k] * cos_a + sx * d_front + sy * d_left).max(0.0);
        }
        out
    }

    /// True on level ground.
    pub fn is_flat(&self) -> bool {
        self.angle_rad == 0.0
    }

    /// The in-plane gravity in the body frame of a vehicle heading θ [m/s²]: g_b = R(θ)ᵀ
    /// (g_plane,x, g_plane,y), forward and leftward; m g_b is the force a level model leaves
    /// out.
    pub fn body_gravity_m_s2(&self, theta_rad: f64) -> [f64; 2] {
        let g = self.gravity_m_s2();
        let (s, c) = theta_rad.sin_cos();
        [c * g[0] + s * g[1], -s * g[0] + c * g[1]]
    }

    /// Gravity in the plane's frame (x, y in the plane, z along its normal) [m/s²].
    pub fn gravity_m_s2(&self) -> [f64; 3] {
        let (sa, ca) = self.angle_rad.sin_cos();
        let (su, cu) = self.uphill_rad.sin_cos();
        [
            -GRAVITY_M_S2 * sa * cu,
            -GRAVITY_M_S2 * sa * su,
            -GRAVITY_M_S2 * ca,
        ]
    }

    /// cos α: the factor of the static normal loads on the slope.
    pub fn normal_scale(&self) -> f64 {
        self.angle_rad.cos()
    }
}

impl TerrainParams {
    /// Builds terrain parameters; μ, f_r must be finite and >= 0, ε finite and > 0.
    pub fn new(mu: f64, f_r: f64, eps_sgn_m_s: f64) -> Result<Self, ParamError> {
        Ok(Self {
            mu: non_negative("mu", mu)?,
            f_r: non_negative("f_r", f_r)?,
            eps_sgn_m_s: positive("eps_sgn_m_s", eps_sgn_m_s)?,
            slope: Slope::FLAT,
        })
    }

    /// The same terrain on `slope`.
    pub fn with_slope(self, slope: Slope) -> Self {
        Self { slope, ..self }
    }

    /// The same terrain, level (what the reduced model and the controllers assume).
    pub fn flat(self) -> Self {
        self.with_slope(Slope::FLAT)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The transferred loads of spec sec. 2b balance the in-plane gravity's pitch and roll
    /// moments at the CoM height and keep the normal sum m g cos α, at every heading.
    #[test]
    fn slope_load_transfer_balances_the_moments_of_in_plane_gravity() {
        let p = VehicleParams::new(14.0, 0.3, 0.12, 0.14, 0.2, 0.11).expect("valid");
        let h = 0.09;
        let slope = Slope::new(10f64.to_radians(), 0.7)
            .and_then(|s| s.with_com_height(h))
            .expect("valid");
        let g = slope.gravity_m_s2();
        for k in 0..16 {
            let theta = k as f64 * 0.4;
            let n = slope.wheel_loads_n(&p, theta);
            let (s, c) = theta.sin_cos();
            let (gbx, gby) = (c * g[0] + s * g[1], -s * g[0] + c * g[1]);
            let sum: f64 = n.iter().sum();
            assert!((sum - 14.0 * GRAVITY_M_S2 * slope.normal_scale()).abs() < 1e-9);
            let (mut mx, mut my) = (0.0, 0.0);
            for (i, id) in WheelId::ALL.iter().enumerate() {
                let (x, y) = p.wheel_xy_m(*id);
                let n_flat = p.static_loads_n()[i] * slope.normal_scale();
                mx += x * (n[i] - n_flat);
                my += y * (n[i] - n_flat);
            }
            assert!((mx - 14.0 * gbx * h).abs() < 1e-9, "θ {theta}: {mx}");
            assert!((my - 14.0 * gby * h).abs() < 1e-9, "θ {theta}: {my}");
        }
        // Level ground or no height: the static loads on cos α.
        let bare = Slope::new(10f64.to_radians(), 0.7).expect("valid");
        assert_eq!(bare.load_transfer_n(&p, 1.0), (0.0, 0.0));
        assert!(Slope::FLAT.with_com_height(-1.0).is_err());
    }

    #[test]
    fn static_loads_sum_to_weight_and_split_by_lever() {
        let p = VehicleParams::new(14.0, 0.3, 0.12, 0.14, 0.2, 0.11).expect("valid");
        let n = p.static_loads_n();
        let sum: f64 = n.iter().sum();
        assert!((sum - 14.0 * GRAVITY_M_S2).abs() < 1e-12);
        // Moment balance about the CoM: front load * l_f = rear load * l_r.
        assert!((n[0] * 0.12 - n[2] * 0.14).abs() < 1e-12);
    }

    #[test]
    fn rejects_non_physical() {
        assert!(VehicleParams::new(0.0, 0.3, 0.12, 0.14, 0.2, 0.11).is_err());
        assert!(VehicleParams::new(14.0, f64::NAN, 0.12, 0.14, 0.2, 0.11).is_err());
        assert!(TerrainParams::new(-0.1, 0.02, 1e-3).is_err());
        assert!(TerrainParams::new(0.5, 0.02, 0.0).is_err());
    }
}
