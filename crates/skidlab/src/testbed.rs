//! The library API for a user's own controller: the same resolved run, plants, metrics,
//! `metrics.json`, `timeseries.csv` and recording as a built-in controller.
//!
//! ```no_run
//! use skidlab::{Plant, Testbed};
//! # fn my_controller() -> skidlab_control::CascadeController { unimplemented!() }
//! let report = Testbed::from_scenario("scenarios/paper-circle.toml")?
//!     .plant(Plant::Rapier)
//!     .out("out/mine")
//!     .run(my_controller())?;
//! println!("final error {} m", report.runs[0].metrics.final_error_m);
//! # Ok::<(), skidlab::Failure>(())
//! ```

use std::path::{Path, PathBuf};

use skidlab_core::{Controller, PlantKind};

use crate::error::Failure;
use crate::output::{PendingPath, RunFiles, finish_recording};
use crate::runner::{MatrixOutputs, RunReport, report, run_one, write_timeseries_header};
use crate::spec::{Overrides, RunSpec};

/// A scenario resolved once, ready to run controllers that skidlab did not write.
#[derive(Debug, Clone)]
pub struct Testbed {
    spec: RunSpec,
    out_dir: Option<PathBuf>,
    save: Option<PathBuf>,
}

impl Testbed {
    /// Reads, checks and resolves a scenario file.
    pub fn from_scenario(path: impl AsRef<Path>) -> Result<Self, Failure> {
        Self::with_overrides(path, &Overrides::default())
    }

    /// [`Testbed::from_scenario`] with command-line style overrides (robot, μ, duration, ...).
    pub fn with_overrides(path: impl AsRef<Path>, ov: &Overrides) -> Result<Self, Failure> {
        Ok(Self {
            spec: RunSpec::load(path.as_ref(), ov)?,
            out_dir: None,
            save: None,
        })
    }

    /// The resolved run: vehicle parameters, d0, the reference, the sample period, ... (what
    /// a controller is allowed to know is in [`RunSpec::control_context`]).
    pub fn spec(&self) -> &RunSpec {
        &self.spec
    }

    /// Runs on this plant only.
    pub fn plant(mut self, p: PlantKind) -> Self {
        self.spec.plants = vec![p];
        self
    }

    /// Runs on these plants ([`Testbed::run_each`] builds one controller per plant).
    pub fn plants(mut self, p: &[PlantKind]) -> Self {
        self.spec.plants = p.to_vec();
        self
    }

    /// Writes `DIR/metrics.json` and `DIR/timeseries.csv` like `skidlab run --out DIR`: the
    /// folder is locked while the run writes it and each file appears complete or not at all.
    pub fn out(mut self, dir: impl Into<PathBuf>) -> Self {
        self.out_dir = Some(dir.into());
        self
    }

    /// Records the run into a rerun `.rrd` file like `skidlab run --save FILE` (written beside
    /// it and renamed into place once complete).
    pub fn save(mut self, rrd: impl Into<PathBuf>) -> Self {
        self.save = Some(rrd.into());
        self
    }

    /// Runs `controller` on the one plant chosen with [`Testbed::plant`] (or the scenario's,
    /// if it names exactly one).
    pub fn run<C: Controller + 'static>(&self, controller: C) -> Result<RunReport, Failure> {
        if self.spec.plants.len() != 1 {
            return Err(Failure::Input(format!(
                "error: `Testbed::run` takes one controller for one plant, and the run has {} plants ({}); choose one with `.plant(...)` or use `run_each`",
                self.spec.plants.len(),
                self.spec
                    .plants
                    .iter()
                    .map(|p| p.name())
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
        let mut once = Some(controller);
        self.run_each(|_, _| {
            once.take()
                .ok_or_else(|| Failure::Runtime("controller already used".into()))
        })
    }

    /// Runs a fresh controller from `make(spec, plant)` on each plant of the run.
    pub fn run_each<C: Controller + 'static>(
        &self,
        mut make: impl FnMut(&RunSpec, PlantKind) -> Result<C, Failure>,
    ) -> Result<RunReport, Failure> {
        let spec = &self.spec;
        let mut files = self
            .out_dir
            .as_deref()
            .map(|d| RunFiles::open("Testbed::out", d))
            .transpose()?;
        let rrd = self
            .save
            .as_deref()
            .map(|p| PendingPath::new_for("Testbed::save", p))
            .transpose()?;
        let rec =
            match &rrd {
                Some(p) => Some(skidlab_viz::Recording::save(p.path(), "skidlab").map_err(
                    |e| Failure::Input(format!("error: cannot open the recording: {e}")),
                )?),
                None => None,
            };
        if let Some(f) = files.as_mut() {
            write_timeseries_header(&mut f.timeseries)?;
        }
        let reference = match rec {
            Some(_) => spec.reference_polyline_m(),
            None => Vec::new(),
        };
        let mut out = MatrixOutputs {
            timeseries: files.as_mut().map(|f| &mut f.timeseries),
            recording: rec.as_ref(),
            validate: false,
        };
        let mut runs = Vec::new();
        for &p in &spec.plants {
            let c = make(spec, p)?;
            let name = c.name().to_string();
            runs.push(run_one(spec, p, Box::new(c), &name, &mut out, &reference)?);
        }
        finish_recording(rec, rrd)?;
        let report = report(spec, runs);
        if let Some(f) = files {
            f.finish(&report)?;
        }
        Ok(report)
    }
}
