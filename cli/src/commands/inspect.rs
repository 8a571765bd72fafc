//! `halfcar inspect`: everything the model computes at one state, for
//! debugging a model or checking it against an independent derivation.

use super::common::{parse_list, print_json, ModelArgs};
use anyhow::{anyhow, Result};
use halfcar_core::coords::{COORD_NAMES, INPUT_NAMES};
use halfcar_core::{ContactLaw, ForceElement, Input, Outputs, State, NQ, NS, NU};
use serde_json::{json, Map, Value};
use std::process::ExitCode;

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Positions q0,...,q10 [rad, m].
    #[arg(long, allow_hyphen_values = true)]
    pub q: String,
    /// Velocities q̇0,...,q̇10 [rad/s, m/s] (default: zero).
    #[arg(long, allow_hyphen_values = true)]
    pub qd: Option<String>,
    /// Anchors s_F,s_R [m] (default: relaxed, e = 0).
    #[arg(long, allow_hyphen_values = true)]
    pub s: Option<String>,
    /// Inputs T_F,T_R,eta_F,eta_R,eta_dot_F,eta_dot_R (default: zero), within the
    /// input limits: |T| ≤ 5000 N·m, |eta| ≤ 1 m, |eta_dot| ≤ 50 m/s.
    #[arg(long, allow_hyphen_values = true)]
    pub u: Option<String>,
    /// Print JSON (the only format; kept for symmetry with other commands).
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let setup = args.model.load()?;
    let (model, limits) = (setup.model, setup.scenario.step.limits);
    let q: [f64; NQ] = parse_list(&args.q, "--q")?;
    let qd: [f64; NQ] = match &args.qd {
        Some(t) => parse_list(t, "--qd")?,
        None => [0.0; NQ],
    };
    let s: [f64; NS] = match &args.s {
        Some(t) => parse_list(t, "--s")?,
        None => model.relaxed_anchors(&q),
    };
    let u: [f64; NU] = match &args.u {
        Some(t) => parse_list(t, "--u")?,
        None => [0.0; NU],
    };
    let state = State { q, qd, s };
    let input = Input::from_array(u);
    // The same limits a run applies (5000 N·m, 1 m, 50 m/s by default).
    input.check(&limits).map_err(|e| {
        anyhow!(
            "--u {}: {e} (limits: torque {} N·m, road height {} m, road rate {} m/s)",
            u.map(|v| v.to_string()).join(","),
            limits.max_torque,
            limits.max_road_height,
            limits.max_road_rate
        )
    })?;
    let eval = model
        .evaluate(&state, &input, ContactLaw::Unilateral)
        .map_err(|e| anyhow!("{e}"))?;
    let m = eval.mass.full();
    let mass_matrix: Vec<Vec<f64>> = (0..NQ)
        .map(|i| (0..NQ).map(|j| m[(i, j)]).collect())
        .collect();
    let mut forces = Map::new();
    for element in ForceElement::ALL {
        let f = model.element_force(element, &state, &input, ContactLaw::Unilateral);
        forces.insert(element.name().into(), json!(f));
    }
    let outputs = Outputs::new(&model, &state, &eval, 0.0, 0);
    let mut out_map = Map::new();
    for (c, v) in Outputs::CHANNELS.iter().zip(outputs.values(&state)) {
        out_map.insert(c.name.into(), json!(v));
    }
    let contacts: Vec<Value> = eval
        .contacts
        .iter()
        .map(|c| {
            json!({
                "penetration_m": c.penetration,
                "normal_force_N": c.normal_force,
                "tread_deflection_m": c.tread_deflection,
                "slip_velocity_mps": c.slip_velocity,
                "longitudinal_force_N": c.longitudinal_force,
                "regime": format!("{:?}", c.regime).to_lowercase(),
            })
        })
        .collect();
    print_json(&json!({
        "coordinates": COORD_NAMES,
        "inputs": INPUT_NAMES,
        "q": q, "qd": qd, "s": s, "u": u,
        "mass_matrix": mass_matrix,
        "forces": forces,
        "net_force": eval.net_force,
        "qdd": eval.qdd,
        "sdot": eval.sdot,
        "contacts": contacts,
        "outputs": out_map,
    }))?;
    Ok(ExitCode::SUCCESS)
}
