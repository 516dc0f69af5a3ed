//! The truth generator of DISCOVERY.md ("How it is tested"): a simulated manoeuvre written as a
//! measured trial would record it — time, midship position, heading, roll, rudder, propeller
//! speed and the two rates — with seeded sensor noise, as CSV that `import`, `compare` and
//! `discover` read directly (units in the header names).
//!
//! Noise (DISCOVERY.md): standard deviations at `nominal` of position 0.2 % L, heading 0.25°,
//! roll 0.1°, rudder 0.2°, propeller speed 0.5 %; `high` is three times that. Each channel's noise
//! is half white and half AR(1) (half the variance each) with coefficient 0.9 per 0.1 s, scaled to
//! the sample interval as 0.9^(Δt/0.1 s). The rates r and p are not in DISCOVERY.md's list; they
//! get white noise of 0.02 °/s (assumption: a fibre-optic rate gyro's short-term noise).

use super::rng::Rng;
/// The first comment line of a synthetic file (its format is the data module's, which reads it).
pub use crate::data::synth_header::ship_comment;
use crate::sim::Record;

/// The noise settings of `synth --noise`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum NoiseLevel {
    None,
    Nominal,
    High,
}

impl NoiseLevel {
    pub fn parse(s: &str) -> Result<NoiseLevel, String> {
        match s {
            "none" => Ok(NoiseLevel::None),
            "nominal" => Ok(NoiseLevel::Nominal),
            "high" => Ok(NoiseLevel::High),
            _ => Err(format!("--noise {s}: expected none, nominal or high")),
        }
    }
    /// Multiplier of the nominal standard deviations.
    pub fn factor(self) -> f64 {
        match self {
            NoiseLevel::None => 0.0,
            NoiseLevel::Nominal => 1.0,
            NoiseLevel::High => 3.0,
        }
    }
}

/// Nominal standard deviations (DISCOVERY.md), in the units of [`COLUMNS`].
pub const POSITION_FRACTION_OF_L: f64 = 0.002;
pub const HEADING_DEG: f64 = 0.25;
pub const ROLL_DEG: f64 = 0.1;
pub const RUDDER_DEG: f64 = 0.2;
pub const RPM_FRACTION: f64 = 0.005;
/// Rate-gyro noise [deg/s] (assumption, see the module text).
pub const RATE_DEGPS: f64 = 0.02;
/// AR(1) coefficient per 0.1 s of the coloured half of the noise.
pub const AR_COEFFICIENT_PER_0_1_S: f64 = 0.9;

/// The CSV header: the channels a trial records, with units (data::import infers them).
pub const COLUMNS: [&str; 9] =
    ["t_s", "x_m", "y_m", "heading_deg", "roll_deg", "rudder_deg", "rpm", "yaw_rate_degps", "roll_rate_degps"];

/// One synthetic trial: the noise-free truth and the noisy measurement, rows of [`COLUMNS`].
#[derive(Debug, Clone)]
pub struct Synthetic {
    pub clean: Vec<[f64; 9]>,
    pub noisy: Vec<[f64; 9]>,
}

impl Synthetic {
    /// RMS of noisy − clean per column (the noise-only RMS of DISCOVERY.md), in column units.
    pub fn noise_rms(&self) -> [f64; 9] {
        let mut out = [0.0; 9];
        let n = self.clean.len().max(1) as f64;
        for (c, n_row) in self.clean.iter().zip(&self.noisy) {
            for k in 0..9 {
                out[k] += (n_row[k] - c[k]).powi(2);
            }
        }
        out.map(|s| (s / n).sqrt())
    }
}

/// Half white, half AR(1) noise of standard deviation `sigma`, `len` samples at `dt`.
pub fn coloured_noise(rng: &mut Rng, sigma: f64, len: usize, dt: f64) -> Vec<f64> {
    if sigma == 0.0 {
        return vec![0.0; len];
    }
    let half = sigma / std::f64::consts::SQRT_2;
    let a = AR_COEFFICIENT_PER_0_1_S.powf(dt / 0.1);
    let innov = (1.0 - a * a).sqrt();
    let mut ar = rng.normal(); // stationary start
    (0..len)
        .map(|i| {
            if i > 0 {
                ar = a * ar + innov * rng.normal();
            }
            half * rng.normal() + half * ar
        })
        .collect()
}

/// The trial a record shows, with noise of `level` drawn from `seed`.
pub fn synthesize(rec: &Record, level: NoiseLevel, seed: u64) -> Synthetic {
    let clean: Vec<[f64; 9]> = rec
        .samples
        .iter()
        .map(|s| {
            [
                s.t,
                s.x,
                s.y,
                s.psi.to_degrees(),
                s.phi.to_degrees(),
                s.delta.to_degrees(),
                s.n * 60.0,
                s.r.to_degrees(),
                s.p.to_degrees(),
            ]
        })
        .collect();
    let len = clean.len();
    let dt = if len > 1 { (clean[len - 1][0] - clean[0][0]) / (len - 1) as f64 } else { 0.1 };
    let f = level.factor();
    let rpm0 = clean.first().map_or(0.0, |r| r[6].abs());
    let sigmas = [
        0.0,
        f * POSITION_FRACTION_OF_L * rec.lpp_m,
        f * POSITION_FRACTION_OF_L * rec.lpp_m,
        f * HEADING_DEG,
        f * ROLL_DEG,
        f * RUDDER_DEG,
        f * RPM_FRACTION * rpm0,
        f * RATE_DEGPS,
        f * RATE_DEGPS,
    ];
    let noise: Vec<Vec<f64>> = (0..9)
        .map(|k| {
            let mut rng = Rng::stream(seed, k as u64 + 1);
            if k >= 7 {
                // Rates: white only.
                (0..len).map(|_| sigmas[k] * rng.normal()).collect()
            } else {
                coloured_noise(&mut rng, sigmas[k], len, dt)
            }
        })
        .collect();
    let noisy = clean
        .iter()
        .enumerate()
        .map(|(i, row)| {
            let mut out = *row;
            for k in 1..9 {
                out[k] += noise[k][i];
            }
            out
        })
        .collect();
    Synthetic { clean, noisy }
}

/// CSV text of rows of [`COLUMNS`], `comment` lines first (each prefixed with `# `).
pub fn to_csv(comment: &[String], rows: &[[f64; 9]]) -> String {
    let mut out = String::with_capacity(rows.len() * 120 + 200);
    for c in comment {
        out.push_str("# ");
        out.push_str(c);
        out.push('\n');
    }
    out.push_str(&COLUMNS.join(","));
    out.push('\n');
    for r in rows {
        let line: Vec<String> = r.iter().map(|v| format!("{v}")).collect();
        out.push_str(&line.join(","));
        out.push('\n');
    }
    out
}
