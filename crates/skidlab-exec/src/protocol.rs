//! The lines of protocol version 1 (`docs/controller-protocol.md`): their encoding on the
//! testbed's side and their decoding on both sides (a controller written in Rust uses
//! [`Handshake::from_json`] and [`SampleMsg::from_json`]).

use std::fmt::Write as _;

use skidlab_control::{RefSample, Trajectory};
use skidlab_core::{GRAVITY_M_S2, PoseSample, TerrainParams, VehicleParams};

use crate::json::{self, Value, push_f64, push_members, push_opt_f64, push_pair, push_str};

/// The protocol's name, sent in the handshake.
pub const PROTOCOL_NAME: &str = "skidlab-controller";
/// The protocol version this crate speaks.
pub const PROTOCOL_VERSION: u32 = 1;

/// What the controller is told before the first sample: what a controller designer may know
/// of the run (never the plant, the true terrain or the initial pose).
#[derive(Debug, Clone, PartialEq)]
pub struct Handshake {
    /// Scenario name (informative).
    pub scenario: String,
    /// T_s: sample period [s].
    pub sample_period_s: f64,
    /// Run duration [s]; samples k = 0..=n_samples−1.
    pub duration_s: f64,
    /// Number of samples of a complete run, floor(duration / T_s) + 1 (as the loop counts).
    pub n_samples: u64,
    /// Scenario seed (a controller with its own randomness should seed from it).
    pub seed: u64,
    /// Vehicle parameters (m, I, l_f, l_r, c, R) from the URDF.
    pub params: VehicleParams,
    /// d0: output point offset / assumed ICR abscissa [m].
    pub d0_m: f64,
    /// Saturation the loop applies to each side [N m], `None` for none.
    pub torque_limit_nm: Option<f64>,
    /// The controller's belief of the terrain (μ belief, f_r, ε).
    pub terrain_belief: TerrainParams,
    /// The reference trajectory of D.
    pub trajectory: Trajectory,
}

impl Handshake {
    /// Number of samples the loop runs for a duration and sample period (its own rounding).
    pub fn samples_of(duration_s: f64, sample_period_s: f64) -> u64 {
        (duration_s / sample_period_s + 1e-9).floor() as u64 + 1
    }

    /// The handshake line (without the newline).
    pub fn to_json(&self) -> String {
        let mut s = String::with_capacity(768);
        s.push_str("{\"type\":\"handshake\",\"protocol\":");
        push_str(&mut s, PROTOCOL_NAME);
        s.push_str(&format!(",\"version\":{PROTOCOL_VERSION},\"scenario\":"));
        push_str(&mut s, &self.scenario);
        s.push(',');
        let period = [
            ("sample_period_s", self.sample_period_s),
            ("duration_s", self.duration_s),
        ];
        push_members(&mut s, &period);
        s.push_str(&format!(
            ",\"n_samples\":{},\"seed\":{}",
            self.n_samples, self.seed
        ));
        let p = &self.params;
        s.push_str(",\"vehicle\":{");
        push_members(
            &mut s,
            &[
                ("mass_kg", p.m()),
                ("yaw_inertia_kgm2", p.i()),
                ("l_front_m", p.l_f()),
                ("l_rear_m", p.l_r()),
                ("half_track_m", p.c()),
                ("wheel_radius_m", p.r()),
            ],
        );
        s.push_str("},\"d0_m\":");
        push_f64(&mut s, self.d0_m);
        s.push_str(",\"torque_limit_nm\":");
        push_opt_f64(&mut s, self.torque_limit_nm);
        s.push_str(",\"gravity_m_s2\":");
        push_f64(&mut s, GRAVITY_M_S2);
        let t = &self.terrain_belief;
        s.push_str(",\"terrain_belief\":{");
        push_members(
            &mut s,
            &[("mu", t.mu), ("f_r", t.f_r), ("eps_sgn_m_s", t.eps_sgn_m_s)],
        );
        s.push_str("},\"trajectory\":");
        push_trajectory(&mut s, &self.trajectory);
        s.push('}');
        s
    }

    /// Reads a handshake line (the controller's side).
    pub fn from_json(line: &str) -> Result<Self, String> {
        let v = json::parse(line).map_err(|e| e.to_string())?;
        if str_at(&v, "type")? != "handshake" {
            return Err("`type` is not \"handshake\"".into());
        }
        let version = num_at(&v, "version")?;
        if version != PROTOCOL_VERSION as f64 {
            return Err(format!(
                "protocol version {version}, this reader speaks {PROTOCOL_VERSION}"
            ));
        }
        let veh = obj_at(&v, "vehicle")?;
        let params = VehicleParams::new(
            num_at(veh, "mass_kg")?,
            num_at(veh, "yaw_inertia_kgm2")?,
            num_at(veh, "l_front_m")?,
            num_at(veh, "l_rear_m")?,
            num_at(veh, "half_track_m")?,
            num_at(veh, "wheel_radius_m")?,
        )
        .map_err(|e| format!("vehicle: {e}"))?;
        let tb = obj_at(&v, "terrain_belief")?;
        let terrain_belief = TerrainParams::new(
            num_at(tb, "mu")?,
            num_at(tb, "f_r")?,
            num_at(tb, "eps_sgn_m_s")?,
        )
        .map_err(|e| format!("terrain_belief: {e}"))?;
        let torque_limit_nm = match v.get("torque_limit_nm") {
            None | Some(Value::Null) => None,
            Some(x) => Some(
                x.as_f64()
                    .ok_or("`torque_limit_nm` is not a number or null")?,
            ),
        };
        Ok(Self {
            scenario: str_at(&v, "scenario")?.to_string(),
            sample_period_s: num_at(&v, "sample_period_s")?,
            duration_s: num_at(&v, "duration_s")?,
            n_samples: uint_at(&v, "n_samples")?,
            seed: uint_at(&v, "seed")?,
            params,
            d0_m: num_at(&v, "d0_m")?,
            torque_limit_nm,
            terrain_belief,
            trajectory: trajectory_from(obj_at(&v, "trajectory")?)?,
        })
    }
}

fn push_trajectory(s: &mut String, t: &Trajectory) {
    // The scenario's own serde form (tag `kind`, fields in order); serde_json prints numbers
    // with ryu like `push_f64`. It cannot fail for this type; `null` keeps the line JSON.
    s.push_str(&serde_json::to_string(t).unwrap_or_else(|_| "null".into()));
}

fn trajectory_from(v: &Value) -> Result<Trajectory, String> {
    let pair = |key: &str| pair_at(v, "trajectory", key);
    match str_at(v, "kind")? {
        "circle" => Ok(Trajectory::Circle {
            centre_m: pair("centre_m")?,
            radius_m: num_at(v, "radius_m")?,
            omega_rad_s: num_at(v, "omega_rad_s")?,
            phase_rad: num_at(v, "phase_rad")?,
        }),
        "figure-eight" => Ok(Trajectory::FigureEight {
            centre_m: pair("centre_m")?,
            half_width_m: num_at(v, "half_width_m")?,
            omega_rad_s: num_at(v, "omega_rad_s")?,
        }),
        "lane-change" => Ok(Trajectory::LaneChange {
            start_m: pair("start_m")?,
            speed_m_s: num_at(v, "speed_m_s")?,
            offset_m: num_at(v, "offset_m")?,
            t_start_s: num_at(v, "t_start_s")?,
            duration_s: num_at(v, "duration_s")?,
        }),
        other => Err(format!("unknown trajectory kind `{other}`")),
    }
}

/// The member `key` of the object `what` as `[x, y]`.
fn pair_at(v: &Value, what: &str, key: &str) -> Result<[f64; 2], String> {
    match v.get(key) {
        Some(Value::Arr(a)) if a.len() == 2 => match (a[0].as_f64(), a[1].as_f64()) {
            (Some(x), Some(y)) => Ok([x, y]),
            _ => Err(format!("{what} `{key}` is not two numbers")),
        },
        _ => Err(format!("{what} `{key}` is missing or not [x, y]")),
    }
}

fn field<'a>(v: &'a Value, key: &str) -> Result<&'a Value, String> {
    v.get(key).ok_or_else(|| format!("missing key `{key}`"))
}

fn num_at(v: &Value, key: &str) -> Result<f64, String> {
    let f = field(v, key)?;
    f.as_f64()
        .ok_or_else(|| format!("`{key}` is {}, not a number", f.kind()))
}

fn uint_at(v: &Value, key: &str) -> Result<u64, String> {
    match field(v, key)? {
        Value::Int(i) => Ok(*i),
        Value::Num(x) => Err(format!(
            "`{key}` = {x} is not a non-negative integer written with digits only"
        )),
        other => Err(format!("`{key}` is {}, not an integer", other.kind())),
    }
}

fn str_at<'a>(v: &'a Value, key: &str) -> Result<&'a str, String> {
    let f = field(v, key)?;
    f.as_str()
        .ok_or_else(|| format!("`{key}` is {}, not a string", f.kind()))
}

fn obj_at<'a>(v: &'a Value, key: &str) -> Result<&'a Value, String> {
    match field(v, key)? {
        o @ Value::Obj(_) => Ok(o),
        other => Err(format!("`{key}` is {}, not an object", other.kind())),
    }
}

/// The pose keys of a sample, in protocol order (after `k`).
pub const SAMPLE_POSE_KEYS: [&str; 4] = ["t_s", "x_m", "y_m", "theta_rad"];

/// The keys of a sample's reference (`ref`), in protocol order, each an (x, y) pair.
pub const SAMPLE_REF_KEYS: [&str; 4] = ["p_m", "d1_m_s", "d2_m_s2", "d3_m_s3"];

/// The values of a sample after k, in protocol order: t_s, x_m, y_m, θ (the
/// [`SAMPLE_POSE_KEYS`]), then ζ*, ζ*', ζ*'', ζ*''' as (x, y) pairs (the [`SAMPLE_REF_KEYS`]).
/// Both framings and the Python bindings send these.
pub fn sample_fields(pose: &PoseSample, r: &RefSample) -> [f64; 12] {
    [
        pose.t_s,
        pose.x_m,
        pose.y_m,
        pose.theta_rad,
        r.p_m[0],
        r.p_m[1],
        r.d1_m_s[0],
        r.d1_m_s[1],
        r.d2_m_s2[0],
        r.d2_m_s2[1],
        r.d3_m_s3[0],
        r.d3_m_s3[1],
    ]
}

/// Writes the sample line of sample k (without the newline) into `out` (cleared first).
pub fn encode_sample(out: &mut String, pose: &PoseSample, r: &RefSample) {
    out.clear();
    out.push_str("{\"type\":\"sample\",\"k\":");
    let _ = write!(out, "{}", pose.k);
    let f = sample_fields(pose, r);
    for (key, v) in SAMPLE_POSE_KEYS.iter().zip(f) {
        out.push_str(",\"");
        out.push_str(key);
        out.push_str("\":");
        push_f64(out, v);
    }
    out.push_str(",\"ref\":{");
    for (i, key) in SAMPLE_REF_KEYS.iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        out.push('"');
        out.push_str(key);
        out.push_str("\":");
        push_pair(out, [f[4 + 2 * i], f[5 + 2 * i]]);
    }
    out.push_str("}}");
}

/// The end line.
pub const END_LINE: &str = "{\"type\":\"end\"}";

/// A sample line as a controller reads it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleMsg {
    /// The measured pose, with k and t_k.
    pub pose: PoseSample,
    /// The reference at t_k.
    pub reference: RefSample,
}

/// A line the controller reads after the handshake.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Incoming {
    /// A sample: answer it.
    Sample(SampleMsg),
    /// The run is over: exit.
    End,
}

impl SampleMsg {
    /// Reads a sample or end line (the controller's side).
    pub fn from_json(line: &str) -> Result<Incoming, String> {
        let v = json::parse(line).map_err(|e| e.to_string())?;
        match str_at(&v, "type")? {
            "end" => return Ok(Incoming::End),
            "sample" => {}
            other => return Err(format!("unknown line type `{other}`")),
        }
        let r = obj_at(&v, "ref")?;
        let pair = |key: &str| pair_at(r, "ref", key);
        Ok(Incoming::Sample(SampleMsg {
            pose: PoseSample {
                k: uint_at(&v, "k")?,
                t_s: num_at(&v, "t_s")?,
                x_m: num_at(&v, "x_m")?,
                y_m: num_at(&v, "y_m")?,
                theta_rad: num_at(&v, "theta_rad")?,
            },
            reference: RefSample {
                p_m: pair("p_m")?,
                d1_m_s: pair("d1_m_s")?,
                d2_m_s2: pair("d2_m_s2")?,
                d3_m_s3: pair("d3_m_s3")?,
            },
        }))
    }
}

/// How samples and replies are framed after the ready line (the handshake and the ready
/// line are always JSON lines).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Framing {
    /// One JSON object per line (the default).
    #[default]
    Json,
    /// Fixed-size little-endian records ([`SAMPLE_RECORD_BYTES`], [`reply_record_bytes`]).
    Binary,
}

/// Size of a binary sample record: k as u64, then t_s, x_m, y_m, theta_rad, ζ_ref (2),
/// ζ_ref' (2), ζ_ref'' (2), ζ_ref''' (2) as f64, all little-endian [bytes].
pub const SAMPLE_RECORD_BYTES: usize = 8 + 12 * 8;

/// k of the binary end record (the rest of it is zeros).
pub const END_K: u64 = u64::MAX;

/// Size of a binary reply with `n_trace` declared channels: k as u64, τ_L, τ_R, then one f64
/// per channel (NaN for no value), little-endian [bytes].
pub fn reply_record_bytes(n_trace: usize) -> usize {
    8 + 16 + 8 * n_trace
}

/// Writes the binary sample record of sample k into `out` (cleared first).
pub fn encode_sample_binary(out: &mut Vec<u8>, pose: &PoseSample, r: &RefSample) {
    out.clear();
    out.extend_from_slice(&pose.k.to_le_bytes());
    for v in sample_fields(pose, r) {
        out.extend_from_slice(&v.to_le_bytes());
    }
}

/// The binary end record.
pub fn end_record_binary() -> Vec<u8> {
    let mut out = vec![0; SAMPLE_RECORD_BYTES];
    out[..8].copy_from_slice(&END_K.to_le_bytes());
    out
}

fn f64_at(b: &[u8], i: usize) -> f64 {
    let mut a = [0; 8];
    a.copy_from_slice(&b[8 * i..8 * i + 8]);
    f64::from_le_bytes(a)
}

fn u64_at(b: &[u8], i: usize) -> u64 {
    let mut a = [0; 8];
    a.copy_from_slice(&b[8 * i..8 * i + 8]);
    u64::from_le_bytes(a)
}

/// Reads a binary sample or end record (the controller's side).
pub fn decode_sample_binary(b: &[u8]) -> Result<Incoming, String> {
    if b.len() != SAMPLE_RECORD_BYTES {
        return Err(format!(
            "a sample record has {SAMPLE_RECORD_BYTES} bytes, not {}",
            b.len()
        ));
    }
    let k = u64_at(b, 0);
    if k == END_K {
        return Ok(Incoming::End);
    }
    let f = |i: usize| f64_at(b, i);
    Ok(Incoming::Sample(SampleMsg {
        pose: PoseSample {
            k,
            t_s: f(1),
            x_m: f(2),
            y_m: f(3),
            theta_rad: f(4),
        },
        reference: RefSample {
            p_m: [f(5), f(6)],
            d1_m_s: [f(7), f(8)],
            d2_m_s2: [f(9), f(10)],
            d3_m_s3: [f(11), f(12)],
        },
    }))
}

/// Writes a binary reply (the controller's side); `trace` holds one value per declared
/// channel, in order.
pub fn encode_reply_binary(out: &mut Vec<u8>, k: u64, tau_l_nm: f64, tau_r_nm: f64, trace: &[f64]) {
    out.clear();
    out.extend_from_slice(&k.to_le_bytes());
    out.extend_from_slice(&tau_l_nm.to_le_bytes());
    out.extend_from_slice(&tau_r_nm.to_le_bytes());
    for v in trace {
        out.extend_from_slice(&v.to_le_bytes());
    }
}

/// Reads a binary reply of `reply_record_bytes(channels.len())` bytes into the torques and
/// the channels' values.
pub fn parse_reply_binary(b: &[u8], channels: &mut [(String, f64)]) -> Result<Reply, String> {
    let want = reply_record_bytes(channels.len());
    if b.len() != want {
        return Err(format!("a reply record has {want} bytes, not {}", b.len()));
    }
    let (tl, tr) = (f64_at(b, 1), f64_at(b, 2));
    for (key, x) in [("tau_l_nm", tl), ("tau_r_nm", tr)] {
        if !x.is_finite() {
            return Err(format!("non-finite torque `{key}` = {x}"));
        }
    }
    for (i, (_, v)) in channels.iter_mut().enumerate() {
        *v = f64_at(b, 3 + i);
    }
    Ok(Reply {
        tau_l_nm: tl,
        tau_r_nm: tr,
        k: Some(u64_at(b, 0)),
    })
}

/// The ready line a controller sends after the handshake.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Ready {
    /// The controller's name (informative), if given.
    pub name: Option<String>,
    /// The trace channels it declares, in order.
    pub trace: Vec<String>,
    /// The framing of samples and replies it asks for.
    pub framing: Framing,
}

impl Ready {
    /// The ready line (without the newline), for a controller written in Rust.
    pub fn to_json(&self) -> String {
        let mut s = format!("{{\"type\":\"ready\",\"version\":{PROTOCOL_VERSION}");
        if let Some(n) = &self.name {
            s.push_str(",\"name\":");
            push_str(&mut s, n);
        }
        if self.framing == Framing::Binary {
            s.push_str(",\"framing\":\"binary\"");
        }
        s.push_str(",\"trace\":[");
        for (i, t) in self.trace.iter().enumerate() {
            if i > 0 {
                s.push(',');
            }
            push_str(&mut s, t);
        }
        s.push_str("]}");
        s
    }

    /// Reads a ready line.
    pub fn from_json(line: &str) -> Result<Self, String> {
        let v = json::parse(line).map_err(|e| e.to_string())?;
        if !matches!(v, Value::Obj(_)) {
            return Err(format!("the line is {}, not an object", v.kind()));
        }
        match v.get("type").and_then(Value::as_str) {
            Some("ready") => {}
            _ => return Err("expected {\"type\":\"ready\",...} first".into()),
        }
        if let Some(ver) = v.get("version")
            && ver.as_f64() != Some(PROTOCOL_VERSION as f64)
        {
            return Err(format!(
                "the controller speaks protocol version {}, skidlab speaks {PROTOCOL_VERSION}",
                match ver {
                    Value::Num(x) => x.to_string(),
                    Value::Int(i) => i.to_string(),
                    other => other.kind().to_string(),
                }
            ));
        }
        let name = match v.get("name") {
            None | Some(Value::Null) => None,
            Some(Value::Str(s)) => Some(s.clone()),
            Some(other) => return Err(format!("`name` is {}, not a string", other.kind())),
        };
        let mut trace = Vec::new();
        match v.get("trace") {
            None | Some(Value::Null) => {}
            Some(Value::Arr(a)) => {
                for x in a {
                    match x {
                        Value::Str(s) if !s.is_empty() => {
                            if let Some(why) = skidlab_core::block::channel_name_problem(s) {
                                return Err(why);
                            }
                            if trace.contains(s) {
                                return Err(format!("trace channel `{s}` declared twice"));
                            }
                            trace.push(s.clone())
                        }
                        other => {
                            return Err(format!(
                                "`trace` entries must be non-empty strings, found {}",
                                other.kind()
                            ));
                        }
                    }
                }
            }
            Some(other) => return Err(format!("`trace` is {}, not an array", other.kind())),
        }
        let framing = match v.get("framing") {
            None | Some(Value::Null) => Framing::Json,
            Some(Value::Str(f)) if f == "json" => Framing::Json,
            Some(Value::Str(f)) if f == "binary" => Framing::Binary,
            Some(other) => {
                return Err(format!(
                    "`framing` must be \"json\" or \"binary\", found {}",
                    match other {
                        Value::Str(f) => format!("\"{f}\""),
                        o => o.kind().to_string(),
                    }
                ));
            }
        };
        Ok(Self {
            name,
            trace,
            framing,
        })
    }
}

/// A reply to sample `k` as a controller writes it (the controller's side of
/// [`parse_reply`]).
pub fn encode_reply(out: &mut String, k: u64, tau_l_nm: f64, tau_r_nm: f64, trace: &[(&str, f64)]) {
    out.clear();
    let _ = write!(out, "{{\"k\":{k},\"tau_l_nm\":");
    push_f64(out, tau_l_nm);
    out.push_str(",\"tau_r_nm\":");
    push_f64(out, tau_r_nm);
    if !trace.is_empty() {
        out.push_str(",\"trace\":{");
        push_members(out, trace);
        out.push('}');
    }
    out.push('}');
}

/// A reply's torques, and the sample index it echoes if it does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reply {
    /// τ_L [N m], finite.
    pub tau_l_nm: f64,
    /// τ_R [N m], finite.
    pub tau_r_nm: f64,
    /// The echoed sample index `k`, if the reply carries one.
    pub k: Option<u64>,
}

/// Reads a reply into the torques and the values of the declared channels (name, value); a
/// declared channel the reply omits, or gives as `null`, is NaN.
pub fn parse_reply(line: &str, channels: &mut [(String, f64)]) -> Result<Reply, String> {
    let v = json::parse(line).map_err(|e| e.to_string())?;
    if !matches!(v, Value::Obj(_)) {
        return Err(format!("the reply is {}, not an object", v.kind()));
    }
    if let Some(t) = v.get("type").and_then(Value::as_str)
        && t != "torques"
    {
        return Err(format!("reply of type `{t}`, expected torques"));
    }
    let torque = |key: &str| -> Result<f64, String> {
        let x = num_at(&v, key)?;
        if x.is_finite() {
            Ok(x)
        } else {
            Err(format!("non-finite torque `{key}` = {x}"))
        }
    };
    let tl = torque("tau_l_nm")?;
    let tr = torque("tau_r_nm")?;
    let k = match v.get("k") {
        None | Some(Value::Null) => None,
        Some(_) => Some(uint_at(&v, "k")?),
    };
    channels.iter_mut().for_each(|(_, x)| *x = f64::NAN);
    match v.get("trace") {
        None | Some(Value::Null) => {}
        Some(Value::Obj(m)) => {
            for (key, val) in m {
                let Some(i) = channels.iter().position(|(n, _)| n == key) else {
                    return Err(format!(
                        "trace channel `{key}` was not declared in the ready line (declared: {})",
                        if channels.is_empty() {
                            "none".to_string()
                        } else {
                            channels
                                .iter()
                                .map(|(n, _)| n.as_str())
                                .collect::<Vec<_>>()
                                .join(", ")
                        }
                    ));
                };
                channels[i].1 = match val {
                    Value::Null => f64::NAN,
                    Value::Num(x) => *x,
                    Value::Int(i) => *i as f64,
                    other => {
                        return Err(format!(
                            "trace channel `{key}` is {}, not a number or null",
                            other.kind()
                        ));
                    }
                };
            }
        }
        Some(other) => return Err(format!("`trace` is {}, not an object", other.kind())),
    }
    Ok(Reply {
        tau_l_nm: tl,
        tau_r_nm: tr,
        k,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn handshake() -> Handshake {
        Handshake {
            scenario: "paper \"circle\"".into(),
            sample_period_s: 1e-3,
            duration_s: 100.0,
            n_samples: 100_001,
            seed: 42,
            params: VehicleParams::new(13.0, 0.3948, 0.12, 0.14, 0.2, 0.11).expect("valid"),
            d0_m: 0.06,
            torque_limit_nm: Some(20.0),
            terrain_belief: TerrainParams::new(0.8, 0.015, 1e-3).expect("valid"),
            trajectory: Trajectory::LaneChange {
                start_m: [0.0, -0.5],
                speed_m_s: 0.7,
                offset_m: 1.5,
                t_start_s: 5.0,
                duration_s: 6.0,
            },
        }
    }

    #[test]
    fn handshake_round_trips() {
        let h = handshake();
        let line = h.to_json();
        assert!(!line.contains('\n'));
        assert_eq!(Handshake::from_json(&line), Ok(h));
        for t in [
            Trajectory::Circle {
                centre_m: [0.0, 0.0],
                radius_m: 2.0,
                omega_rad_s: 0.2,
                phase_rad: 0.1,
            },
            Trajectory::FigureEight {
                centre_m: [1.0, -1.0],
                half_width_m: 3.0,
                omega_rad_s: 0.15,
            },
        ] {
            let h = Handshake {
                trajectory: t,
                torque_limit_nm: None,
                ..handshake()
            };
            assert_eq!(Handshake::from_json(&h.to_json()), Ok(h));
        }
    }

    /// The trajectory's JSON is the documented one (docs/controller-protocol.md), to the byte.
    #[test]
    fn trajectory_json_is_the_documented_form() {
        let cases = [
            (
                Trajectory::Circle {
                    centre_m: [0.0, 0.0],
                    radius_m: 2.0,
                    omega_rad_s: 0.2,
                    phase_rad: 0.1,
                },
                r#"{"kind":"circle","centre_m":[0.0,0.0],"radius_m":2.0,"omega_rad_s":0.2,"phase_rad":0.1}"#,
            ),
            (
                Trajectory::FigureEight {
                    centre_m: [1.0, -1.0],
                    half_width_m: 3.0,
                    omega_rad_s: 0.15,
                },
                r#"{"kind":"figure-eight","centre_m":[1.0,-1.0],"half_width_m":3.0,"omega_rad_s":0.15}"#,
            ),
            (
                handshake().trajectory,
                r#"{"kind":"lane-change","start_m":[0.0,-0.5],"speed_m_s":0.7,"offset_m":1.5,"t_start_s":5.0,"duration_s":6.0}"#,
            ),
        ];
        for (t, want) in cases {
            let mut s = String::new();
            push_trajectory(&mut s, &t);
            assert_eq!(s, want);
        }
    }

    #[test]
    fn sample_round_trips() {
        let pose = PoseSample {
            k: 12,
            t_s: 0.012,
            x_m: 0.1,
            y_m: -1e-17,
            theta_rad: 3.5,
        };
        let r = Trajectory::paper_circle().eval(0.012);
        let mut s = String::new();
        encode_sample(&mut s, &pose, &r);
        assert_eq!(
            SampleMsg::from_json(&s),
            Ok(Incoming::Sample(SampleMsg { pose, reference: r }))
        );
        assert_eq!(SampleMsg::from_json(END_LINE), Ok(Incoming::End));
    }

    #[test]
    fn replies_are_checked() {
        let mut ch = vec![("a".to_string(), 0.0), ("b".to_string(), 0.0)];
        let mut s = String::new();
        encode_reply(&mut s, 12, 1.5, -2.0, &[("b", 3.0)]);
        assert_eq!(
            parse_reply(&s, &mut ch),
            Ok(Reply {
                tau_l_nm: 1.5,
                tau_r_nm: -2.0,
                k: Some(12)
            })
        );
        assert!(ch[0].1.is_nan() && ch[1].1 == 3.0);
        assert_eq!(
            parse_reply("{\"tau_l_nm\":1,\"tau_r_nm\":2}", &mut ch).map(|r| r.k),
            Ok(None)
        );
        assert!(ch[1].1.is_nan(), "a channel not sent at a sample is NaN");
        for (bad, why) in [
            ("{\"tau_l_nm\":1}", "missing key `tau_r_nm`"),
            ("{\"tau_l_nm\":NaN,\"tau_r_nm\":1}", "non-finite"),
            (
                "{\"tau_l_nm\":1,\"tau_r_nm\":\"2\"}",
                "a string, not a number",
            ),
            (
                "{\"tau_l_nm\":1,\"tau_r_nm\":2,\"trace\":{\"c\":1}}",
                "not declared",
            ),
            ("[1,2]", "not an object"),
            ("tau 1 2", "not JSON"),
            (
                "{\"k\":-1,\"tau_l_nm\":1,\"tau_r_nm\":2}",
                "not a non-negative integer",
            ),
        ] {
            let e = parse_reply(bad, &mut ch).expect_err(bad);
            assert!(e.contains(why), "{bad}: {e}");
        }
    }

    #[test]
    fn binary_records_round_trip() {
        let pose = PoseSample {
            k: 7,
            t_s: 0.007,
            x_m: -0.1,
            y_m: 1e-300,
            theta_rad: -3.5,
        };
        let r = Trajectory::paper_circle().eval(0.007);
        let mut b = Vec::new();
        encode_sample_binary(&mut b, &pose, &r);
        assert_eq!(b.len(), SAMPLE_RECORD_BYTES);
        assert_eq!(
            decode_sample_binary(&b),
            Ok(Incoming::Sample(SampleMsg { pose, reference: r }))
        );
        assert_eq!(
            decode_sample_binary(&end_record_binary()),
            Ok(Incoming::End)
        );
        let mut ch = vec![("a".to_string(), 0.0)];
        encode_reply_binary(&mut b, 7, 1.5, -2.0, &[4.0]);
        assert_eq!(
            parse_reply_binary(&b, &mut ch),
            Ok(Reply {
                tau_l_nm: 1.5,
                tau_r_nm: -2.0,
                k: Some(7)
            })
        );
        assert_eq!(ch[0].1, 4.0);
        encode_reply_binary(&mut b, 7, f64::INFINITY, -2.0, &[4.0]);
        assert!(parse_reply_binary(&b, &mut ch).is_err());
        assert!(parse_reply_binary(&b[..20], &mut ch).is_err());
    }

    #[test]
    fn ready_lines() {
        let r = Ready {
            name: Some("pd".into()),
            trace: vec!["e_x_m".into()],
            framing: Framing::Binary,
        };
        assert_eq!(Ready::from_json(&r.to_json()), Ok(r));
        assert!(Ready::from_json("{\"type\":\"ready\",\"framing\":\"xml\"}").is_err());
        assert_eq!(
            Ready::from_json("{\"type\":\"ready\"}"),
            Ok(Ready::default())
        );
        assert!(Ready::from_json("{\"type\":\"ready\",\"version\":2}").is_err());
        assert!(Ready::from_json("{\"tau_l_nm\":0,\"tau_r_nm\":0}").is_err());
        assert!(Ready::from_json("{\"type\":\"ready\",\"trace\":[\"a\",\"a\"]}").is_err());
        // The separators of the channels column, and control characters, are refused (probe:
        // `a;b`, `c=d` and a newline made timeseries.csv unreadable).
        for bad in ["a;b", "c=d", "e\\nf"] {
            let line = format!("{{\"type\":\"ready\",\"trace\":[\"{bad}\"]}}");
            let e = Ready::from_json(&line).expect_err(bad);
            assert!(e.contains("names may not hold"), "{bad}: {e}");
        }
    }
}
