//! Road height profiles `eta(x)` and their slope, evaluated under each tire
//! from its position (docs/model.md: `eta_k = eta(x_tk)`, `η̇_k = eta'(x_tk) ẋ_tk`).
//!
//! Every profile is continuous in height. A car at the docs/model.md initial
//! position has its tires at about x = −0.80 m (rear) and x = +0.73 m
//! (front), so features placed at x ≥ 1 m lie ahead of both tires.

use super::iso8608::RandomRoad;
use std::f64::consts::PI;
use std::sync::Arc;

/// Road height profile `eta(x)` [m] along the track coordinate `x` [m].
/// It is a `RoadSource`: an offline nonlinear run samples it at every
/// integrator stage under each tire (`halfcar_core::road`).
#[derive(Clone, Debug, PartialEq)]
pub enum Road {
    /// `eta = 0` everywhere.
    Flat,
    /// One smooth (raised-cosine) bump of `height` [m] (negative: a dip),
    /// `length` [m] long, starting at `position` [m]:
    /// `eta = height (1 − cos(2π (x − position)/length)) / 2` on the bump, 0 elsewhere.
    Bump {
        height: f64,
        length: f64,
        position: f64,
    },
    /// `eta = amplitude sin(2π (x − start)/wavelength)` for `x ≥ start`, 0 before.
    Sinusoid {
        /// Amplitude [m].
        amplitude: f64,
        /// Wavelength [m].
        wavelength: f64,
        /// Where the waves begin [m].
        start: f64,
    },
    /// Linear interpolation in a table of `(x, height)` points; the end
    /// heights are held beyond the table.
    Table(RoadTable),
    /// A random road of an ISO 8608 class, from a seed.
    Random(RandomRoad),
}

impl Road {
    /// Height [m] and slope `d eta/dx` [1] at `x` [m].
    pub fn height_and_slope(&self, x: f64) -> (f64, f64) {
        match self {
            Road::Flat => (0.0, 0.0),
            Road::Bump {
                height,
                length,
                position,
            } => {
                let u = (x - position) / length;
                if (0.0..=1.0).contains(&u) {
                    let a = 2.0 * PI * u;
                    (
                        0.5 * height * (1.0 - a.cos()),
                        0.5 * height * a.sin() * 2.0 * PI / length,
                    )
                } else {
                    (0.0, 0.0)
                }
            }
            Road::Sinusoid {
                amplitude,
                wavelength,
                start,
            } => {
                if x < *start {
                    (0.0, 0.0)
                } else {
                    let k = 2.0 * PI / wavelength;
                    let a = k * (x - start);
                    (amplitude * a.sin(), amplitude * k * a.cos())
                }
            }
            Road::Table(table) => table.height_and_slope(x),
            Road::Random(road) => road.height_and_slope(x),
        }
    }

    /// Check that the profile's height stays within `max_height` [m] (the
    /// input limit `InputLimits::max_road_height`), so that a run is not
    /// refused halfway; the error names the field, the value and the limit.
    /// (The road rate depends on the car's speed; a run refuses it with
    /// the time.)
    pub fn check_height(&self, max_height: f64) -> Result<(), String> {
        let (field, value) = match self {
            Road::Flat => return Ok(()),
            Road::Bump { height, .. } => ("height", *height),
            Road::Sinusoid { amplitude, .. } => ("amplitude", *amplitude),
            Road::Table(t) => (
                "points",
                t.points().map(|(_, h)| h).fold(
                    0.0,
                    |m: f64, h| {
                        if h.abs() > m.abs() {
                            h
                        } else {
                            m
                        }
                    },
                ),
            ),
            Road::Random(r) => ("class", r.max_abs_height()),
        };
        if value.abs() > max_height {
            return Err(format!(
                "`{field}` = {value} m: the road height would exceed the input limit of \
                 {max_height} m"
            ));
        }
        Ok(())
    }

    /// Check the numbers of the profile; the error names the offending field.
    pub fn validate(&self) -> Result<(), String> {
        let finite = |name: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(format!("`{name}` must be finite"))
            }
        };
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("`{name}` must be > 0"))
            }
        };
        match self {
            Road::Flat | Road::Table(_) | Road::Random(_) => Ok(()),
            Road::Bump {
                height,
                length,
                position,
            } => {
                finite("height", *height)?;
                positive("length", *length)?;
                finite("position", *position)
            }
            Road::Sinusoid {
                amplitude,
                wavelength,
                start,
            } => {
                finite("amplitude", *amplitude)?;
                positive("wavelength", *wavelength)?;
                finite("start", *start)
            }
        }
    }
}

/// A sorted table of `(x [m], height [m])` points, linearly interpolated.
#[derive(Clone, Debug, PartialEq)]
pub struct RoadTable {
    x: Arc<[f64]>,
    height: Arc<[f64]>,
}

impl RoadTable {
    /// Build from points; `x` must be finite and strictly increasing, at
    /// least one point.
    pub fn new(points: &[[f64; 2]]) -> Result<RoadTable, String> {
        if points.is_empty() {
            return Err("`points` needs at least one [x, height] pair".into());
        }
        for (i, p) in points.iter().enumerate() {
            if !(p[0].is_finite() && p[1].is_finite()) {
                return Err(format!("`points[{i}]` must be finite"));
            }
            if i > 0 && p[0] <= points[i - 1][0] {
                return Err(format!(
                    "`points[{i}]`: x = {} must be greater than the previous x = {} (sort the table)",
                    p[0],
                    points[i - 1][0]
                ));
            }
        }
        Ok(RoadTable {
            x: points.iter().map(|p| p[0]).collect(),
            height: points.iter().map(|p| p[1]).collect(),
        })
    }

    /// Build from heights sampled every `dx` [m] from `x0` [m].
    pub(crate) fn uniform(x0: f64, dx: f64, heights: Vec<f64>) -> RoadTable {
        let x = (0..heights.len()).map(|i| x0 + dx * i as f64).collect();
        RoadTable {
            x,
            height: heights.into(),
        }
    }

    /// The table's points `(x, height)`.
    pub fn points(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.x.iter().copied().zip(self.height.iter().copied())
    }

    /// Height [m] and slope [1] at `x`: linear between points, the end
    /// heights held (slope 0) outside the table.
    pub fn height_and_slope(&self, x: f64) -> (f64, f64) {
        let n = self.x.len();
        if n == 1 || x <= self.x[0] || x.is_nan() {
            return (self.height[0], 0.0);
        }
        if x >= self.x[n - 1] {
            return (self.height[n - 1], 0.0);
        }
        // First index with x_i > x; 1 ≤ i ≤ n − 1 here.
        let i = self.x.partition_point(|&xi| xi <= x);
        let (x0, x1) = (self.x[i - 1], self.x[i]);
        let (h0, h1) = (self.height[i - 1], self.height[i]);
        let slope = (h1 - h0) / (x1 - x0);
        (h0 + slope * (x - x0), slope)
    }
}

impl halfcar_core::RoadSource for Road {
    #[inline]
    fn sample(&self, x: f64) -> (f64, f64) {
        self.height_and_slope(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Central difference of the height, to check each analytic slope.
    fn numeric_slope(road: &Road, x: f64) -> f64 {
        let h = 1e-6;
        (road.height_and_slope(x + h).0 - road.height_and_slope(x - h).0) / (2.0 * h)
    }

    #[test]
    fn slopes_are_derivatives_of_heights() {
        let roads = [
            Road::Bump {
                height: 0.03,
                length: 0.5,
                position: 2.0,
            },
            Road::Sinusoid {
                amplitude: 0.01,
                wavelength: 3.0,
                start: 1.0,
            },
            Road::Table(RoadTable::new(&[[0.0, 0.0], [1.0, 0.02], [3.0, -0.01]]).unwrap()),
        ];
        for road in &roads {
            for i in 0..400 {
                let x = -1.0 + 0.01234 * i as f64;
                let (_, s) = road.height_and_slope(x);
                assert!(
                    (s - numeric_slope(road, x)).abs() < 1e-5,
                    "{road:?} at x = {x}"
                );
            }
        }
    }

    #[test]
    fn bump_has_its_height_at_its_middle_and_is_zero_outside() {
        let road = Road::Bump {
            height: 0.05,
            length: 0.4,
            position: 2.0,
        };
        assert!((road.height_and_slope(2.2).0 - 0.05).abs() < 1e-15);
        assert_eq!(road.height_and_slope(1.99), (0.0, 0.0));
        assert_eq!(road.height_and_slope(2.41), (0.0, 0.0));
    }

    #[test]
    fn table_interpolates_and_holds_its_ends() {
        let t = RoadTable::new(&[[0.0, 0.0], [2.0, 0.04]]).unwrap();
        assert_eq!(t.height_and_slope(1.0), (0.02, 0.02));
        assert_eq!(t.height_and_slope(-5.0), (0.0, 0.0));
        assert_eq!(t.height_and_slope(9.0), (0.04, 0.0));
        assert!(RoadTable::new(&[[0.0, 0.0], [0.0, 1.0]]).is_err());
        assert!(RoadTable::new(&[]).is_err());
    }
}
