//! Typed kinds: every name a scenario or a command line can choose from (plant, controller,
//! estimator, integrator, wheel contact, side coupling, η2 source). Each is an enum read by serde (scenario
//! files, where toml gives the error its line and column) and by `FromStr` (command lines,
//! where clap uses it as the value parser). An unknown name is an error at the point of
//! reading that lists the valid names; there is no fallback anywhere.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// An unknown name for a kind, with the valid names.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown {what} `{given}`: expected one of {}", expected.join(", "))]
pub struct UnknownKind {
    /// What was being named (`plant`, `controller`, ...).
    pub what: &'static str,
    /// The name given.
    pub given: String,
    /// The valid names (and aliases such as `all`).
    pub expected: Vec<&'static str>,
}

macro_rules! kind_enum {
    (
        $(#[$meta:meta])*
        $name:ident, $what:literal {
            $( $(#[$vmeta:meta])* $var:ident => $s:literal ),+ $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
        pub enum $name {
            $( $(#[$vmeta])* #[serde(rename = $s)] $var, )+
        }

        impl $name {
            /// Every value, in the order `all` runs them.
            pub const ALL: &'static [$name] = &[ $($name::$var),+ ];
            /// Every name, in the order of [`Self::ALL`].
            pub const NAMES: &'static [&'static str] = &[ $($s),+ ];
            /// What this kind names, for messages.
            pub const WHAT: &'static str = $what;

            /// The name used in files, flags and outputs.
            pub fn name(self) -> &'static str {
                match self { $($name::$var => $s),+ }
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(self.name())
            }
        }

        // Read from a string only, so that a number or a table (`{ chain = {} }`, which serde's
        // derived enum reading took as the variant) is refused with the valid names.
        impl<'de> Deserialize<'de> for $name {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                struct Names;
                impl serde::de::Visitor<'_> for Names {
                    type Value = $name;
                    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                        let quoted: Vec<String> =
                            $name::NAMES.iter().map(|n| format!("`{n}`")).collect();
                        write!(f, "a {} name, one of {}", $what, quoted.join(", "))
                    }
                    fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<$name, E> {
                        match v {
                            $($s => Ok($name::$var),)+
                            other => Err(E::unknown_variant(other, $name::NAMES)),
                        }
                    }
                }
                d.deserialize_str(Names)
            }
        }

        impl FromStr for $name {
            type Err = UnknownKind;
            fn from_str(s: &str) -> Result<Self, UnknownKind> {
                match s.trim() {
                    $($s => Ok($name::$var),)+
                    other => Err(UnknownKind {
                        what: $what,
                        given: other.to_string(),
                        expected: Self::NAMES.to_vec(),
                    }),
                }
            }
        }
    };
}

kind_enum! {
    /// A plant: the reduced model, the planar Caracciolo model, or rapier.
    PlantKind, "plant" {
        /// Reduced model on the ICR constraint (spec sec. 3).
        Reduced => "reduced",
        /// Planar Caracciolo model with regularised Coulomb friction (spec sec. 2).
        Planar => "planar",
        /// rapier3d rigid bodies on Coulomb contact.
        Rapier => "rapier",
    }
}

kind_enum! {
    /// A built-in controller.
    ControllerKind, "controller" {
        /// The paper's adaptive law (spec sec. 6).
        Adaptive => "adaptive",
        /// The paper's state-feedback law (spec sec. 6).
        StateFeedback => "state-feedback",
        /// skidlab's cascade with a body-frame integral (the `robust` preset of the cascade).
        Robust => "robust",
        /// The plain cascade.
        Cascade => "cascade",
        /// Disturbance observer remedy.
        Dob => "dob",
        /// Integral-action remedy.
        Integral => "integral",
        /// ICR-adaptive remedy.
        IcrAdaptive => "icr-adaptive",
    }
}

kind_enum! {
    /// The estimator of ζ and its derivatives.
    EstimatorKind, "estimator" {
        /// Step-by-step super-twisting differentiator (spec sec. 5).
        Sta => "sta",
        /// Levant's robust exact differentiator.
        Levant => "levant",
    }
}

kind_enum! {
    /// Discretisation of the super-twisting stages.
    Discretisation, "discretisation" {
        /// Closed-form implicit (backward) Euler of the set-valued stage; no chattering.
        Implicit => "implicit",
        /// Explicit (forward) Euler, as a Simulink fixed-step model would do.
        Explicit => "explicit",
    }
}

kind_enum! {
    /// Integrator of the analytic plants.
    IntegratorKind, "integrator" {
        /// Bogacki–Shampine 3rd order, fixed step.
        Ode3 => "ode3",
        /// Classical RK4, fixed step.
        Rk4 => "rk4",
        /// Rosenbrock ROS2 (W-method), fixed step.
        Ros2 => "ros2",
        /// Dormand–Prince 5(4), adaptive.
        Dopri5 => "dopri5",
    }
}

kind_enum! {
    /// Wheel contact geometry of the rapier plant (docs/physics.md).
    WheelContact, "wheel contact" {
        /// A ball of the wheel radius (the default).
        Sphere => "sphere",
        /// The URDF's cylinder collision.
        Cylinder => "cylinder",
        /// A cylinder reduced to one contact point.
        CylinderOnePoint => "cylinder-one-point",
    }
}

kind_enum! {
    /// Drivetrain coupling of the two wheels of a side in the rapier plant (docs/physics.md).
    SideCoupling, "side coupling" {
        /// Each wheel takes τ_side / 2 and spins on its own (the default).
        None => "none",
        /// A chain per side: both wheels of a side turn alike, as the reduced model assumes.
        Chain => "chain",
    }
}

kind_enum! {
    /// Source of η2 = −d0 ω in the paper's controller.
    Eta2SourceKind, "eta2 source" {
        /// η2 = −d0 (ζ̂''·e2)/η1, the paper's chain.
        Acceleration => "acceleration",
        /// ω from a super-twisting differentiator of the measured heading.
        Heading => "heading",
    }
}

/// Prefix of an external-process controller on the command line and in scenarios.
pub const EXEC_PREFIX: &str = "exec:";

/// A controller to run: built in, or an external process speaking the controller protocol
/// (`exec:COMMAND`, docs/controller-protocol.md).
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum ControllerChoice {
    /// A built-in controller.
    Builtin(ControllerKind),
    /// An external process, run through `sh -c COMMAND`.
    Exec(String),
}

impl ControllerChoice {
    /// The name in outputs: the built-in name, or `exec:COMMAND`.
    pub fn name(&self) -> String {
        match self {
            ControllerChoice::Builtin(k) => k.name().to_string(),
            ControllerChoice::Exec(c) => format!("{EXEC_PREFIX}{c}"),
        }
    }
}

impl fmt::Display for ControllerChoice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name())
    }
}

impl From<ControllerKind> for ControllerChoice {
    fn from(k: ControllerKind) -> Self {
        ControllerChoice::Builtin(k)
    }
}

impl From<ControllerChoice> for String {
    fn from(c: ControllerChoice) -> String {
        c.name()
    }
}

impl TryFrom<String> for ControllerChoice {
    type Error = UnknownKind;
    fn try_from(s: String) -> Result<Self, UnknownKind> {
        s.parse()
    }
}

impl FromStr for ControllerChoice {
    type Err = UnknownKind;
    fn from_str(s: &str) -> Result<Self, UnknownKind> {
        let t = s.trim();
        if let Some(cmd) = t.strip_prefix(EXEC_PREFIX) {
            if cmd.trim().is_empty() {
                return Err(UnknownKind {
                    what: "controller",
                    given: t.to_string(),
                    expected: vec!["exec:COMMAND with a non-empty COMMAND"],
                });
            }
            return Ok(ControllerChoice::Exec(cmd.trim().to_string()));
        }
        t.parse::<ControllerKind>()
            .map(ControllerChoice::Builtin)
            .map_err(|mut e| {
                e.expected.push("exec:COMMAND");
                e
            })
    }
}

/// Parses a plant list from a command line: `all`, one name, or `a,b`. Empty lists and
/// repeated names are errors.
pub fn parse_plants(s: &str) -> Result<Vec<PlantKind>, UnknownKind> {
    if s.trim() == "all" {
        return Ok(PlantKind::ALL.to_vec());
    }
    let list = split_list(s)
        .into_iter()
        .map(str::parse)
        .collect::<Result<Vec<PlantKind>, _>>()
        .map_err(|mut e| {
            e.expected.push("all");
            e
        })?;
    non_empty_unique(list, "plant", s, &["reduced", "planar", "rapier", "all"])
}

/// Parses a controller list from a command line: `all` (every built-in), `both` (the paper's
/// two), one name, `a,b`, or `exec:COMMAND` (the whole rest of the text is the command, commas
/// included). Empty lists and repeated names are errors.
pub fn parse_controllers(s: &str) -> Result<Vec<ControllerChoice>, UnknownKind> {
    let t = s.trim();
    if t.starts_with(EXEC_PREFIX) {
        return Ok(vec![t.parse()?]);
    }
    let list = match t {
        "all" => ControllerKind::ALL.iter().map(|&k| k.into()).collect(),
        "both" => vec![
            ControllerKind::Adaptive.into(),
            ControllerKind::StateFeedback.into(),
        ],
        // `both` and `all` stand for their controllers inside a list too (`both,robust`).
        _ => {
            let mut out: Vec<ControllerChoice> = Vec::new();
            for item in split_list(t) {
                match item {
                    "all" => out.extend(ControllerKind::ALL.iter().map(|&k| k.into())),
                    "both" => out.extend([
                        ControllerKind::Adaptive.into(),
                        ControllerKind::StateFeedback.into(),
                    ]),
                    _ => out.push(item.parse().map_err(|mut e: UnknownKind| {
                        e.expected.extend(["both", "all"]);
                        e
                    })?),
                }
            }
            out
        }
    };
    non_empty_unique(
        list,
        "controller",
        s,
        &["adaptive", "robust", "both", "all"],
    )
}

fn split_list(s: &str) -> Vec<&str> {
    s.split(',')
        .map(str::trim)
        .filter(|x| !x.is_empty())
        .collect()
}

fn non_empty_unique<T: PartialEq>(
    list: Vec<T>,
    what: &'static str,
    given: &str,
    examples: &[&'static str],
) -> Result<Vec<T>, UnknownKind> {
    let repeated = list.iter().enumerate().any(|(i, a)| list[..i].contains(a));
    if list.is_empty() || repeated {
        return Err(UnknownKind {
            what,
            given: given.to_string(),
            expected: examples.to_vec(),
        });
    }
    Ok(list)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // a failed unwrap is a failed test
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_through_from_str_and_serde() {
        for &k in ControllerKind::ALL {
            assert_eq!(k.name().parse::<ControllerKind>(), Ok(k));
            let json = format!("\"{}\"", k.name());
            let back: ControllerKind = serde_json_like(&json);
            assert_eq!(back, k);
        }
        for &k in PlantKind::ALL {
            assert_eq!(k.to_string().parse::<PlantKind>(), Ok(k));
        }
    }

    // serde without serde_json: a tiny string deserializer.
    fn serde_json_like<T: for<'de> Deserialize<'de>>(quoted: &str) -> T {
        use serde::de::IntoDeserializer;
        let s = quoted.trim_matches('"').to_string();
        let d: serde::de::value::StringDeserializer<serde::de::value::Error> =
            s.into_deserializer();
        T::deserialize(d).expect("known name")
    }

    #[test]
    fn unknown_names_list_the_valid_ones() {
        let e = "robustt".parse::<ControllerChoice>().unwrap_err();
        let m = e.to_string();
        assert!(m.contains("unknown controller `robustt`"), "{m}");
        assert!(
            m.contains("icr-adaptive") && m.contains("exec:COMMAND"),
            "{m}"
        );
        let e = parse_plants("reduced,rapid").unwrap_err().to_string();
        assert!(e.contains("`rapid`") && e.contains("all"), "{e}");
    }

    #[test]
    fn lists_expand_and_refuse_empty_or_repeated() {
        assert_eq!(parse_plants("all").unwrap(), PlantKind::ALL.to_vec());
        assert_eq!(parse_controllers("both").unwrap().len(), 2);
        assert_eq!(
            parse_controllers("all").unwrap().len(),
            ControllerKind::ALL.len()
        );
        assert!(parse_plants(",").is_err());
        assert!(parse_controllers("robust,robust").is_err());
        // `both` inside a list is its two controllers (was: "unknown controller `both`",
        // though the message listed `both` as valid); a repeat through it is still refused.
        let b = parse_controllers("both,robust").unwrap();
        assert_eq!(b.len(), 3);
        assert_eq!(b[2], ControllerChoice::Builtin(ControllerKind::Robust));
        assert!(parse_controllers("both,adaptive").is_err());
        let exec = parse_controllers("exec:python3 c.py --k 1,2").unwrap();
        assert_eq!(
            exec,
            vec![ControllerChoice::Exec("python3 c.py --k 1,2".into())]
        );
        assert!(parse_controllers("exec:  ").is_err());
    }
}
