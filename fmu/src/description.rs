//! `modelDescription.xml` for FMI 2.0 co-simulation, and the GUID: a hash
//! of the description itself, so it is stable across builds and changes
//! exactly when the interface (variables, defaults) does.

use crate::variables::{reals, Real, WINGS_VR};
use halfcar_core::{Params, StepConfig};
use std::fmt::Write;
use std::sync::OnceLock;

/// Name of the shared library inside the FMU (`binaries/linux64/halfcar.so`).
pub const MODEL_IDENTIFIER: &str = "halfcar";

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The description with `guid` filled in.
fn render(guid: &str) -> String {
    let defaults = Params::default();
    let rows = reals();
    let mut x = String::new();
    let w = &mut x;
    let _ = writeln!(w, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        w,
        r#"<fmiModelDescription fmiVersion="2.0" modelName="halfcar" guid="{guid}" description="Pitch-plane model of a formula-student car (halfcar MODEL.md), nonlinear, RK4 at dt" generationTool="halfcar-fmu {}" variableNamingConvention="structured" numberOfEventIndicators="0">"#,
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(
        w,
        r#"  <CoSimulation modelIdentifier="{MODEL_IDENTIFIER}" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="false" canSerializeFMUstate="false" providesDirectionalDerivative="false"/>"#
    );
    let mut units: Vec<&str> = rows.iter().map(|r| r.unit).collect();
    units.sort_unstable();
    units.dedup();
    let _ = writeln!(w, "  <UnitDefinitions>");
    for u in &units {
        let _ = writeln!(w, r#"    <Unit name="{}"/>"#, escape(u));
    }
    let _ = writeln!(w, "  </UnitDefinitions>");
    let _ = writeln!(
        w,
        r#"  <DefaultExperiment startTime="0" stopTime="3" stepSize="{:?}"/>"#,
        StepConfig::default().dt
    );
    let _ = writeln!(w, "  <ModelVariables>");
    let mut outputs = Vec::new();
    for (index, row) in rows.iter().enumerate() {
        let (attrs, start) = match row.real {
            Real::Input(_) => (r#"causality="input" variability="continuous""#, Some(0.0)),
            Real::Channel(_) | Real::State(_) => {
                outputs.push(index + 1);
                (
                    r#"causality="output" variability="continuous" initial="calculated""#,
                    None,
                )
            }
            Real::Dt => (
                r#"causality="parameter" variability="fixed" initial="exact""#,
                Some(StepConfig::default().dt),
            ),
            Real::Param(i) => (
                r#"causality="parameter" variability="fixed" initial="exact""#,
                defaults.get(Params::FIELDS[i].name),
            ),
        };
        let start = start
            .map(|v| format!(r#" start="{v:?}""#))
            .unwrap_or_default();
        let _ = writeln!(
            w,
            r#"    <ScalarVariable name="{}" valueReference="{}" {attrs} description="{}"><Real unit="{}"{start}/></ScalarVariable>"#,
            escape(&row.name),
            row.vr,
            escape(&row.description),
            escape(row.unit)
        );
    }
    let _ = writeln!(
        w,
        r#"    <ScalarVariable name="wings" valueReference="{WINGS_VR}" causality="parameter" variability="fixed" initial="exact" description="wings on"><Boolean start="false"/></ScalarVariable>"#
    );
    let _ = writeln!(w, "  </ModelVariables>");
    let _ = writeln!(w, "  <ModelStructure>");
    for tag in ["Outputs", "InitialUnknowns"] {
        let _ = writeln!(w, "    <{tag}>");
        for i in &outputs {
            let _ = writeln!(w, r#"      <Unknown index="{i}"/>"#);
        }
        let _ = writeln!(w, "    </{tag}>");
    }
    let _ = writeln!(w, "  </ModelStructure>");
    let _ = writeln!(w, "</fmiModelDescription>");
    x
}

fn fnv1a(seed: u64, bytes: &[u8]) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325 ^ seed;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The GUID: 128 bits of FNV-1a over the description without its GUID.
pub fn guid() -> &'static str {
    static GUID: OnceLock<String> = OnceLock::new();
    GUID.get_or_init(|| {
        let body = render("");
        let (a, b) = (
            fnv1a(0, body.as_bytes()),
            fnv1a(0x9e37_79b9_7f4a_7c15, body.as_bytes()),
        );
        format!(
            "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
            a >> 32,
            (a >> 16) & 0xffff,
            a & 0xffff,
            b >> 48,
            b & 0xffff_ffff_ffff
        )
    })
}

/// The complete `modelDescription.xml`.
pub fn model_description() -> String {
    render(guid())
}
