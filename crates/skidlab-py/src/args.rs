//! Python arguments → a resolved [`RunSpec`]: the scenario (a path, or the name of a built-in
//! scenario), the plant name and the keyword overrides.

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::PyDict;
use skidlab::{Overrides, RunSpec};
use skidlab_core::PlantKind;

use crate::{data, errors};

/// The keyword overrides accepted by `run`, `Sim` and the environment, as in `skidlab run`.
pub const OVERRIDE_KEYS: &[&str] = &[
    "duration_s",
    "mu",
    "seed",
    "robot",
    "terrain",
    "mu_belief",
    "speed_m_s",
    "package_path",
    "wheel_radius_m",
    "lock_joint",
    "xacro_args",
];

fn bad_value(py: Python<'_>, key: &str, v: &Bound<'_, PyAny>, want: &str) -> PyErr {
    let shown = v
        .repr()
        .map(|r| r.to_string())
        .unwrap_or_else(|_| "?".into());
    errors::input(
        py,
        format!("error: invalid value {shown} for `{key}`: expected {want}"),
    )
}

/// A seed: an integer from 0 to 2^64 − 1 (a bool or a float is refused), as `InputError`.
pub fn seed(py: Python<'_>, key: &str, v: &Bound<'_, PyAny>) -> PyResult<u64> {
    if v.is_instance_of::<pyo3::types::PyBool>() {
        return Err(bad_value(py, key, v, "an integer from 0 to 2^64 - 1"));
    }
    v.extract::<u64>()
        .map_err(|_| bad_value(py, key, v, "an integer from 0 to 2^64 - 1"))
}

/// A positive count (`timeseries_every`): an integer from 1 to 2^64 − 1, as `InputError`.
pub fn count(py: Python<'_>, key: &str, v: &Bound<'_, PyAny>) -> PyResult<u64> {
    match v.extract::<u64>() {
        Ok(n) if n >= 1 && !v.is_instance_of::<pyo3::types::PyBool>() => Ok(n),
        _ => Err(bad_value(py, key, v, "an integer from 1 to 2^64 - 1")),
    }
}

fn number(py: Python<'_>, key: &str, v: &Bound<'_, PyAny>) -> PyResult<f64> {
    if v.is_instance_of::<pyo3::types::PyBool>() {
        return Err(bad_value(py, key, v, "a number"));
    }
    v.extract::<f64>()
        .map_err(|_| bad_value(py, key, v, "a number"))
}

/// One value or a list of them (`"a"`, `["a", "b"]`), each extracted as `T`.
fn one_or_many<'py, T: FromPyObjectOwned<'py>>(
    py: Python<'py>,
    key: &str,
    v: &Bound<'py, PyAny>,
    want: &str,
) -> PyResult<Vec<T>> {
    if let Ok(one) = v.extract::<T>()
        && !v.is_instance_of::<pyo3::types::PyList>()
        && !v.is_instance_of::<pyo3::types::PyTuple>()
    {
        return Ok(vec![one]);
    }
    v.extract::<Vec<T>>()
        .map_err(|_| bad_value(py, key, v, want))
}

/// xacro arguments: a dict of names to values (str, a number as Python writes it, a bool as
/// `true` / `false`), as `--xacro-arg NAME:=VALUE`.
fn xacro_args(py: Python<'_>, key: &str, v: &Bound<'_, PyAny>) -> PyResult<Vec<(String, String)>> {
    let want = "a dict of argument names to values";
    let d = v
        .cast::<PyDict>()
        .map_err(|_| bad_value(py, key, v, want))?;
    let mut out = Vec::new();
    for (k, val) in d.iter() {
        let name: String = k.extract().map_err(|_| bad_value(py, key, v, want))?;
        let value = match val.extract::<String>() {
            Ok(s) => s,
            // TOML's spelling of booleans, as the scenario key writes them.
            Err(_) if val.is_instance_of::<pyo3::types::PyBool>() => {
                val.is_truthy().map(|b| b.to_string())?
            }
            Err(_) => val
                .str()
                .map_err(|_| bad_value(py, key, v, want))?
                .to_string(),
        };
        if let Some(why) = skidlab_scenario::xacro_arg_problem(&name, &value) {
            return Err(errors::input(
                py,
                format!("error: invalid value for `{key}`: `{name}`: {why}"),
            ));
        }
        out.push((name, value));
    }
    Ok(out)
}

/// The overrides of a keyword dict; `None` values are ignored, unknown keys refused.
pub fn overrides(py: Python<'_>, kw: Option<&Bound<'_, PyDict>>) -> PyResult<Overrides> {
    let mut ov = Overrides::default();
    let Some(kw) = kw else { return Ok(ov) };
    for (k, v) in kw.iter() {
        let key: String = k.extract()?;
        if v.is_none() {
            continue;
        }
        match key.as_str() {
            "duration_s" => ov.duration_s = Some(number(py, &key, &v)?),
            "mu" => ov.mu = Some(number(py, &key, &v)?),
            "mu_belief" => ov.mu_belief_scale = Some(number(py, &key, &v)?),
            "speed_m_s" => ov.speed_m_s = Some(number(py, &key, &v)?),
            "seed" => ov.seed = Some(seed(py, &key, &v)?),
            "robot" => {
                ov.robot = Some(
                    v.extract::<PathBuf>()
                        .map_err(|_| bad_value(py, &key, &v, "a path"))?,
                )
            }
            "package_path" => {
                ov.urdf.package_path = one_or_many(py, &key, &v, "a folder path or a list of them")?
            }
            "wheel_radius_m" => ov.urdf.wheel_radius = Some(number(py, &key, &v)?),
            "lock_joint" => {
                ov.urdf.lock_joint = one_or_many(py, &key, &v, "a joint name or a list of them")?
            }
            "xacro_args" => ov.urdf.xacro_arg = xacro_args(py, &key, &v)?,
            "terrain" => {
                ov.terrain = Some(
                    v.extract::<String>()
                        .map_err(|_| bad_value(py, &key, &v, "a preset name"))?,
                )
            }
            _ => {
                return Err(errors::input(
                    py,
                    format!(
                        "error: unknown option `{key}`: expected one of {}",
                        OVERRIDE_KEYS.join(", ")
                    ),
                ));
            }
        }
    }
    Ok(ov)
}

/// The scenario of `scenario`: a path (str or os.PathLike), or, for a name without a file of
/// that name (`"paper-circle"`), a built-in scenario written out for this load.
pub fn scenario_path(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
) -> PyResult<(PathBuf, Option<data::Materialized>)> {
    let p: PathBuf = scenario.extract().map_err(|_| {
        bad_value(
            py,
            "scenario",
            scenario,
            "a scenario path or a built-in scenario name",
        )
    })?;
    if !p.exists()
        && let Some(name) = p.to_str()
        && let Some(r) = data::materialize(name)
    {
        let m = r.map_err(|e| errors::simulation(py, format!("error: {e}")))?;
        return Ok((m.path.clone(), Some(m)));
    }
    Ok((p, None))
}

/// The CLI flags in skidlab's messages and the keyword arguments they stand for here.
const FLAGS: &[(&str, &str)] = &[
    ("--duration", "duration_s"),
    ("--mu", "mu"),
    ("--mu-belief", "mu_belief"),
    ("--speed", "speed_m_s"),
    ("--seed", "seed"),
    ("--robot", "robot"),
    ("--terrain", "terrain"),
    ("--package-path", "package_path"),
    ("--wheel-radius", "wheel_radius_m"),
    ("--lock-joint", "lock_joint"),
    ("--xacro-arg", "xacro_args"),
];

/// A message of skidlab's that names a CLI flag (`` `--duration` ``) with the keyword
/// argument instead: `` `duration_s` (`--duration` on the CLI) ``.
fn keyword_names(msg: String) -> String {
    let mut m = msg;
    for (flag, kw) in FLAGS {
        let quoted = format!("`{flag}`");
        if m.contains(&quoted) {
            m = m.replace(&quoted, &format!("`{kw}` ({quoted} on the CLI)"));
        }
    }
    m
}

/// Reads, checks and resolves the scenario with the overrides. A built-in scenario is named
/// `builtin:<name>` in the spec (and so in the report), its robot `builtin:robots/<file>`,
/// not the temporary copy they were read from (removed here).
pub fn load(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    kw: Option<&Bound<'_, PyDict>>,
) -> PyResult<RunSpec> {
    let ov = overrides(py, kw)?;
    let (path, copy) = scenario_path(py, scenario)?;
    let mut spec = RunSpec::load(&path, &ov).map_err(|f| match f {
        skidlab::Failure::Input(m) => errors::input(py, keyword_names(m)),
        other => errors::failure(py, other),
    })?;
    if let Some(c) = copy {
        spec.scenario_path = PathBuf::from(format!("builtin:{}", c.name));
        if let Some(n) = c.builtin_name(&spec.robot_path) {
            spec.robot_path = n;
        }
    }
    Ok(spec)
}

/// A plant name (`reduced`, `planar`, `rapier`).
pub fn plant(py: Python<'_>, name: &str) -> PyResult<PlantKind> {
    name.parse::<PlantKind>()
        .map_err(|e| errors::input(py, format!("error: {e}")))
}
