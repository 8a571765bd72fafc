//! Human names for every recorded column, output channel and excitation,
//! in one table, for titles, axis titles and legends. Keyed by the full
//! column name of `halfcar_core::record::COLUMNS` (`q.x_f`, `speed`, …);
//! the linear model's `heave` and the `frf` inputs are here too. Kept in
//! the host because the coordinates (not only the output channels) need
//! names and the core's coordinate tables are out of the pictures' reach.

/// `(column, label)`; a test checks that every column has one.
const LABELS: &[(&str, &str)] = &[
    ("time", "time"),
    ("step", "step count"),
    ("speed", "forward speed"),
    ("accel_x", "forward acceleration"),
    ("accel_y", "vertical acceleration"),
    ("pitch_accel", "pitch acceleration"),
    ("pitch_rate", "pitch rate"),
    ("wheel_speed_F", "front wheel speed"),
    ("wheel_speed_R", "rear wheel speed"),
    ("wheel_surface_speed_F", "front wheel surface speed"),
    ("wheel_surface_speed_R", "rear wheel surface speed"),
    ("psi_F", "front suspension angle"),
    ("psi_R", "rear suspension angle"),
    ("travel_F", "front suspension travel"),
    ("travel_R", "rear suspension travel"),
    ("normal_force_F", "front tire load"),
    ("normal_force_R", "rear tire load"),
    ("long_force_F", "front tire longitudinal force"),
    ("long_force_R", "rear tire longitudinal force"),
    ("sliding_F", "front tire sliding"),
    ("sliding_R", "rear tire sliding"),
    ("energy_kinetic", "kinetic energy"),
    ("energy_gravity", "gravitational energy"),
    ("energy_elastic", "elastic energy"),
    ("energy_total", "total mechanical energy"),
    ("pitch", "frame pitch"),
    ("heave", "frame heave"),
    ("q.theta_f", "frame pitch"),
    ("q.x_f", "frame position"),
    ("q.y_f", "frame height"),
    ("q.theta_wF", "front wheel angle"),
    ("q.theta_wR", "rear wheel angle"),
    ("q.theta_tF", "front tire belt angle"),
    ("q.theta_tR", "rear tire belt angle"),
    ("q.y_tF", "front tire centre height"),
    ("q.y_tR", "rear tire centre height"),
    ("q.beta_R", "rear link angle"),
    ("q.beta_F", "front link angle"),
    ("qd.theta_f", "frame pitch rate"),
    ("qd.x_f", "frame forward speed"),
    ("qd.y_f", "frame vertical speed"),
    ("qd.theta_wF", "front wheel rate"),
    ("qd.theta_wR", "rear wheel rate"),
    ("qd.theta_tF", "front tire belt rate"),
    ("qd.theta_tR", "rear tire belt rate"),
    ("qd.y_tF", "front tire centre vertical speed"),
    ("qd.y_tR", "rear tire centre vertical speed"),
    ("qd.beta_R", "rear link rate"),
    ("qd.beta_F", "front link rate"),
    ("s.s_F", "front contact anchor"),
    ("s.s_R", "rear contact anchor"),
    ("u.T_F", "front drive torque"),
    ("u.T_R", "rear drive torque"),
    ("u.eta_F", "road height at the front tire"),
    ("u.eta_R", "road height at the rear tire"),
    ("u.eta_dot_F", "road height rate at the front tire"),
    ("u.eta_dot_R", "road height rate at the rear tire"),
    ("road-both", "road height at both tires"),
    ("road-delay", "road height, rear tire delayed"),
    ("road-front", "road height at the front tire"),
    ("road-rear", "road height at the rear tire"),
    ("torque-front", "front drive torque"),
    ("torque-rear", "rear drive torque"),
];

/// The human label of a column, channel or `frf` input; the name itself
/// when it has none.
pub fn label(name: &str) -> &str {
    LABELS
        .iter()
        .find(|(n, _)| *n == name)
        .map_or(name, |(_, l)| l)
}

/// A unit as printed: `m/s^2` → `m/s²`, `N*m` → `N·m`, `1` → empty.
pub fn unit(unit: &str) -> String {
    if unit == "1" {
        return String::new();
    }
    unit.replace("^2", "²").replace("^3", "³").replace('*', "·")
}

/// `label [unit]` (no brackets for a unitless quantity).
pub fn with_unit(label: &str, u: &str) -> String {
    let u = unit(u);
    if u.is_empty() {
        label.to_string()
    } else {
        format!("{label} [{u}]")
    }
}

/// The unit of a ratio `out/in`, with parentheses where `in` is a product.
pub fn ratio_unit(out: &str, input: &str) -> String {
    let (o, i) = (unit(out), unit(input));
    let o = if o.is_empty() { "1".to_string() } else { o };
    if i.contains('·') || i.contains('/') {
        format!("{o}/({i})")
    } else {
        format!("{o}/{i}")
    }
}

/// Title of a frequency response plot, e.g. "Front tire load response to
/// rear drive torque".
pub fn response_title(channel: &str, input: &str) -> String {
    capitalised(&format!("{} response to {}", label(channel), label(input)))
}

/// `text` with its first letter in upper case.
pub fn capitalised(text: &str) -> String {
    let mut c = text.chars();
    match c.next() {
        Some(f) => f.to_uppercase().chain(c).collect(),
        None => String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use halfcar_core::frf::Excitation;
    use halfcar_core::record::COLUMNS;

    #[test]
    fn every_column_channel_and_input_has_a_label() {
        let mut names: Vec<String> = COLUMNS
            .iter()
            .map(|c| format!("{}{}", c.group.prefix(), c.name))
            .collect();
        names.extend(
            halfcar_core::Outputs::CHANNELS
                .iter()
                .map(|c| c.name.to_string()),
        );
        names.extend(
            halfcar_core::linear::CHANNELS
                .iter()
                .map(|c| c.name.to_string()),
        );
        names.extend(Excitation::NAMES.iter().map(|n| n.to_string()));
        for n in &names {
            assert!(LABELS.iter().any(|(k, _)| k == n), "`{n}` has no label");
            assert!(!label(n).contains('_'), "`{n}`: label with an underscore");
        }
        assert_eq!(
            with_unit(label("normal_force_F"), "N"),
            "front tire load [N]"
        );
        assert_eq!(ratio_unit("rad", "N*m"), "rad/(N·m)");
        assert_eq!(unit("m/s^2"), "m/s²");
        assert_eq!(
            response_title("heave", "road-front"),
            "Frame heave response to road height at the front tire"
        );
    }
}
