//! Scenario files (TOML): the schema, and its translation into a `Scenario`.
//!
//! Every table refuses unknown keys, and every error names the file, and the
//! key where the parser can tell. The schema is documented with an example in
//! docs/scenarios.md; `examples/standing-start.toml` is the built-in default.

use super::drive::{Drive, DriveRow, TableMode};
use super::iso8608::{Class, RandomRoad, RandomSpec};
use super::road::{Road, RoadTable};
use super::{Initial, Scenario};
use anyhow::{anyhow, Context, Result};
use halfcar_core::PlantKind;
use halfcar_core::{Integrator, StepConfig, NQ};
use serde::Deserialize;
use std::path::Path;

/// Top level of a scenario file.
#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct ScenarioFile {
    /// Short name for reports (default: the file name without `.toml`).
    name: Option<String>,
    /// Simulated duration [s].
    duration: f64,
    /// `"nonlinear"` (default) or `"linear"`.
    #[serde(default)]
    model: ModelName,
    /// Step [s] (default 0.001).
    dt: Option<f64>,
    /// `rk4` (default), `semi-implicit-euler`, `linearly-implicit-euler`.
    integrator: Option<String>,
    /// Integrator substeps per step (default 1).
    substeps: Option<u32>,
    /// Wings on (default false).
    #[serde(default)]
    wings: bool,
    /// A parameter file, relative to this file's folder.
    params: Option<String>,
    #[serde(default = "equilibrium")]
    initial: InitialSection,
    drive: DriveSection,
    #[serde(default = "flat")]
    road: RoadSection,
    /// The test sections, read by `testing::Spec` (docs/testing.md); a
    /// plain run ignores them.
    #[serde(default, rename = "override")]
    #[allow(dead_code)]
    overrides: Option<toml::Value>,
    #[serde(default, rename = "fault")]
    #[allow(dead_code)]
    faults: Option<toml::Value>,
    #[serde(default, rename = "event")]
    #[allow(dead_code)]
    events: Option<toml::Value>,
    #[serde(default, rename = "check")]
    #[allow(dead_code)]
    checks: Option<toml::Value>,
}

#[derive(Deserialize, Debug, Default, Clone, Copy)]
#[serde(rename_all = "lowercase")]
enum ModelName {
    #[default]
    Nonlinear,
    Linear,
}

// Variants without fields are written `V {}`: serde ignores unknown keys
// beside the tag of a unit variant even with `deny_unknown_fields`.
#[derive(Deserialize, Debug)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
enum InitialSection {
    /// The static equilibrium.
    Equilibrium {},
    /// Given coordinates and velocities.
    State {
        q: [f64; NQ],
        #[serde(default)]
        qd: Option<[f64; NQ]>,
    },
}

#[derive(Deserialize, Debug)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
enum DriveSection {
    /// `torque = [T_F, T_R]` [N·m].
    Constant { torque: [f64; 2] },
    /// `rows = [[t, T_F, T_R], …]`, `mode = "linear" | "steps"`.
    Table {
        #[serde(default)]
        mode: ModeName,
        rows: Vec<[f64; 3]>,
    },
}

#[derive(Deserialize, Debug, Default, Clone, Copy)]
#[serde(rename_all = "lowercase")]
enum ModeName {
    #[default]
    Linear,
    Steps,
}

#[derive(Deserialize, Debug)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
enum RoadSection {
    Flat {},
    Bump {
        height: f64,
        length: f64,
        position: f64,
    },
    Sinusoid {
        amplitude: f64,
        wavelength: f64,
        #[serde(default = "default_start")]
        start: f64,
    },
    Table {
        points: Vec<[f64; 2]>,
    },
    Iso8608 {
        class: String,
        seed: u64,
        start: Option<f64>,
        fade: Option<f64>,
        length: Option<f64>,
        n_min: Option<f64>,
        n_max: Option<f64>,
        dx: Option<f64>,
    },
}

fn equilibrium() -> InitialSection {
    InitialSection::Equilibrium {}
}

fn flat() -> RoadSection {
    RoadSection::Flat {}
}

fn default_start() -> f64 {
    1.0
}

impl Scenario {
    /// Read a scenario file.
    pub fn from_file(path: &Path) -> Result<Scenario> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read scenario file {}", path.display()))?;
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "scenario".into());
        let mut scenario =
            Scenario::from_toml(&text, &stem).map_err(|e| anyhow!("{}: {e:#}", path.display()))?;
        if let Some(p) = &scenario.params_file {
            if p.is_relative() {
                let dir = path.parent().unwrap_or(Path::new("."));
                scenario.params_file = Some(dir.join(p));
            }
        }
        Ok(scenario)
    }

    /// Parse scenario TOML; `default_name` names it if the text does not.
    /// A `params` path is returned as written (relative paths unresolved).
    pub fn from_toml(text: &str, default_name: &str) -> Result<Scenario> {
        let file: ScenarioFile =
            toml::from_str(text).map_err(|e| anyhow!("{}", e.to_string().trim_end()))?;
        let key = |k: &str, reason: String| anyhow!("key `{k}`: {reason}");
        if !(file.duration.is_finite() && file.duration > 0.0) {
            return Err(key(
                "duration",
                "must be a positive number of seconds".into(),
            ));
        }
        let mut step = StepConfig::default();
        if let Some(dt) = file.dt {
            step.dt = dt;
        }
        if let Some(n) = file.substeps {
            step.substeps = n;
        }
        if let Some(name) = &file.integrator {
            step.integrator = integrator_from_name(name).map_err(|e| key("integrator", e))?;
        }
        step.validate().map_err(|e| {
            let k = if step.substeps == 0 || step.substeps > 10_000 {
                "substeps"
            } else {
                "dt"
            };
            key(k, e.to_string())
        })?;
        let initial = match file.initial {
            InitialSection::Equilibrium {} => Initial::Equilibrium,
            InitialSection::State { q, qd } => {
                let qd = qd.unwrap_or([0.0; NQ]);
                if q.iter().chain(&qd).any(|v| !v.is_finite()) {
                    return Err(key("initial", "`q` and `qd` must be finite".into()));
                }
                Initial::Given { q, qd }
            }
        };
        let drive = match file.drive {
            DriveSection::Constant { torque } => {
                if torque.iter().any(|t| !t.is_finite()) {
                    return Err(key("drive.torque", "must be finite".into()));
                }
                Drive::Constant(torque)
            }
            DriveSection::Table { mode, rows } => {
                let mode = match mode {
                    ModeName::Linear => TableMode::Linear,
                    ModeName::Steps => TableMode::Steps,
                };
                let rows = rows
                    .iter()
                    .map(|r| DriveRow {
                        time: r[0],
                        torque: [r[1], r[2]],
                    })
                    .collect();
                Drive::table(rows, mode).map_err(|e| key("drive", e))?
            }
        };
        let limit = step.limits.max_torque;
        if drive.max_abs_torque() > limit {
            return Err(key(
                "drive",
                format!("a torque exceeds the input limit of {limit} N·m"),
            ));
        }
        let road = road_from(file.road).map_err(|e| key("road", e))?;
        Ok(Scenario {
            name: file.name.unwrap_or_else(|| default_name.to_string()),
            duration: file.duration,
            model: match file.model {
                ModelName::Nonlinear => PlantKind::Nonlinear,
                ModelName::Linear => PlantKind::Linear,
            },
            params_file: file.params.map(Into::into),
            step,
            wings: file.wings,
            initial,
            drive,
            road,
        })
    }
}

/// An integrator by name, or an error listing the names.
pub fn integrator_from_name(name: &str) -> std::result::Result<Integrator, String> {
    Integrator::from_name(name).ok_or_else(|| {
        let names: Vec<_> = Integrator::ALL.iter().map(|i| i.name()).collect();
        format!(
            "unknown integrator `{name}` (choose one of {})",
            names.join(", ")
        )
    })
}

fn road_from(section: RoadSection) -> std::result::Result<Road, String> {
    let road = match section {
        RoadSection::Flat {} => Road::Flat,
        RoadSection::Bump {
            height,
            length,
            position,
        } => Road::Bump {
            height,
            length,
            position,
        },
        RoadSection::Sinusoid {
            amplitude,
            wavelength,
            start,
        } => Road::Sinusoid {
            amplitude,
            wavelength,
            start,
        },
        RoadSection::Table { points } => Road::Table(RoadTable::new(&points)?),
        RoadSection::Iso8608 {
            class,
            seed,
            start,
            fade,
            length,
            n_min,
            n_max,
            dx,
        } => {
            let class = Class::from_letter(&class)
                .ok_or_else(|| format!("`class` must be one of A to H, not `{class}`"))?;
            let mut spec = RandomSpec::new(class, seed);
            let fields = [
                (&mut spec.start, start),
                (&mut spec.fade, fade),
                (&mut spec.length, length),
                (&mut spec.n_min, n_min),
                (&mut spec.n_max, n_max),
                (&mut spec.dx, dx),
            ];
            for (slot, value) in fields {
                if let Some(v) = value {
                    *slot = v;
                }
            }
            Road::Random(RandomRoad::generate(spec)?)
        }
    };
    road.validate()?;
    Ok(road)
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = "duration = 2.0\n[drive]\nkind = \"constant\"\ntorque = [0.0, 300.0]\n";

    #[test]
    fn a_minimal_file_takes_the_defaults() {
        let s = Scenario::from_toml(MINIMAL, "x").unwrap();
        assert_eq!(s.name, "x");
        assert_eq!(s.step, StepConfig::default());
        assert_eq!(s.initial, Initial::Equilibrium);
        assert_eq!(s.road, Road::Flat);
        assert_eq!(s.model, PlantKind::Nonlinear);
        assert!(!s.wings);
    }

    #[test]
    fn unknown_keys_are_refused_at_every_level() {
        let drive = "[drive]\nkind = \"constant\"\ntorque = [0.0, 1.0]\n";
        for text in [
            format!("colour = 1\n{MINIMAL}"),
            format!("{MINIMAL}[road]\nkind = \"bump\"\nheight = 0.1\nlength = 1.0\nposition = 2.0\nwidth = 3.0\n"),
            format!("{MINIMAL}[initial]\nkind = \"equilibrium\"\nq = [0.0]\n"),
            format!("{MINIMAL}[road]\nkind = \"flat\"\nheight = 0.0\n"),
            format!("duration = 1.0\n{drive}mode = \"steps\"\n"),
            format!("{MINIMAL}[road]\nkind = \"cobbles\"\n"),
        ] {
            let err = format!("{:#}", Scenario::from_toml(&text, "x").unwrap_err());
            assert!(err.contains("unknown"), "{text}: {err}");
        }
    }

    #[test]
    fn bad_values_name_their_key() {
        let cases = [
            ("duration = -1.0", "duration"),
            ("dt = 0.0", "dt"),
            ("substeps = 0", "substeps"),
            ("integrator = \"leapfrog\"", "integrator"),
        ];
        for (line, k) in cases {
            let text = MINIMAL.replace("duration = 2.0", &format!("duration = 2.0\n{line}"));
            let text = if k == "duration" {
                MINIMAL.replace("duration = 2.0", line)
            } else {
                text
            };
            let err = format!("{:#}", Scenario::from_toml(&text, "x").unwrap_err());
            assert!(err.contains(&format!("`{k}`")), "{line}: {err}");
        }
        let text = format!("{MINIMAL}[road]\nkind = \"iso8608\"\nclass = \"Z\"\nseed = 1\n");
        let err = format!("{:#}", Scenario::from_toml(&text, "x").unwrap_err());
        assert!(err.contains("`class`"), "{err}");
    }
}
