//! Open-loop replays of measured runs (DISCOVERY.md step 8): the runs as the replays see them
//! with their noise floors, and the report's RMS before and after, gap closed and measures.

use super::estimate::{self, estimate};
use super::{Options, rms};
use crate::data::compare::{Comparison, compare, measured_record, side_by_side};
use crate::data::{Measured, RecordMeasures};
use crate::model::Ship;
use serde_json::{Map, Value, json};

/// The runs as the replays see them (velocities and rates smoothed, see
/// [`estimate::smoothed_measured`]) and the noise floors of the compared channels (deg, deg/s,
/// deg, deg, kn, m): raw − smoothed for the measured heading, heel and track; for the estimated
/// rate, drift and speed the spread of the estimate when the floor is added once more.
pub(super) fn floors_of(ship: &Ship, runs: &[Measured], h: f64) -> Vec<(Measured, [f64; 7])> {
    runs.iter()
        .map(|m| {
            let e = estimate(ship, m, h);
            let sf = &e.smooth_full;
            let tr = &m.traces;
            let n = tr.len();
            let mut noisy = m.clone();
            let shift = n / 3;
            for i in 0..n {
                let j = (i + shift) % n;
                noisy.traces.x[i] += tr.x[j] - sf.x[j];
                noisy.traces.y[i] += tr.y[j] - sf.y[j];
                noisy.traces.psi[i] += tr.psi[j] - sf.psi[j];
            }
            let e2 = estimate(ship, &noisy, h);
            let s2 = &e2.smooth_full;
            let d = |f: &dyn Fn(usize) -> f64| rms(&(0..n).map(f).collect::<Vec<_>>());
            let floors = [
                d(&|i| (tr.psi[i] - sf.psi[i]).to_degrees()),
                d(&|i| (s2.r[i] - sf.r[i]).to_degrees()),
                d(&|i| (s2.beta[i] - sf.beta[i]).to_degrees()),
                d(&|i| (tr.phi[i] - sf.phi[i]).to_degrees()),
                d(&|i| crate::units::mps_to_kn(s2.speed[i] - sf.speed[i])),
                d(&|i| (tr.x[i] - sf.x[i]).hypot(tr.y[i] - sf.y[i])),
                h,
            ];
            (estimate::smoothed_measured(m, &e), floors)
        })
        .collect()
}

/// The RMS per run and channel of the replays of `runs` by `ship`, set up as
/// [`super::discover`] sets up its own (the same smoothing, start and channels as `rms_after`).
/// The test protocol replays with the truth: the floor an open-loop replay of these noisy runs
/// can reach, which holds the input noise (rudder, rpm) and the initial-state error besides the
/// output noise.
pub fn replay_rms(base: &Ship, ship: &Ship, runs: &[Measured], opt: &Options) -> Result<Value, String> {
    let first = runs.first().ok_or("no runs")?;
    let u0 = estimate::typical_speed(first).max(0.05);
    let h = opt.half_width_s.unwrap_or_else(|| estimate::default_half_width(base, u0));
    let mut r = resimulate(base, ship, &floors_of(base, runs, h), runs);
    Ok(r.remove("rms_after").unwrap_or(Value::Null))
}

/// Replays every run with the baseline and the improved ship: RMS before/after, the noise
/// floor, the gap closed, and the measures (data, baseline, improved).
///
/// `runs` are the runs as the replays see them ([`floors_of`]: velocities and rates smoothed),
/// `data` the same runs as measured, in the same order. A run that records its own velocities
/// gives the data's measures as measured, as `import` and `compare` show them: the MARIN turn's
/// steady drift is 19.9° so (DATA.md: 19.6°), against 21.6° from the smoothed positions, which
/// that file prints to 10 m beyond 1000 m. A run with positions only gives them from the
/// smoothed velocities, nearer the truth than the import's local slopes (a synthesized Otello
/// 20° turn with nominal noise: steady V/V0 0.638 from the smoothed velocities and 0.657 from
/// the import's, against 0.623 noise-free).
pub fn resimulate(
    base: &Ship,
    improved: &Ship,
    runs: &[(Measured, [f64; 7])],
    data: &[Measured],
) -> Map<String, Value> {
    let mut before = Map::new();
    let mut after = Map::new();
    let mut noise = Map::new();
    let mut closed = Map::new();
    let mut measures = Map::new();
    let mut errors = Vec::new();
    debug_assert_eq!(runs.len(), data.len(), "every replayed run with its measured record");
    for ((m, fl), measured) in runs.iter().zip(data) {
        let name = m.file.clone();
        // RMS from the replay started one half-width in (an interior state estimate; the one
        // at the first sample is one-sided and an unstable ship amplifies its error); the
        // measures from the whole run (they need the first execute).
        let h = fl[6];
        let mt = estimate::trimmed(m, h);
        let (cb, ci): (Result<Comparison, String>, Result<Comparison, String>) =
            (compare(base, &mt), compare(improved, &mt));
        let (wb, wi) = (compare(base, m), compare(improved, m));
        match (cb, ci) {
            (Ok(b), Ok(i)) => {
                let (mut rb, mut ra, mut rn, mut rg) = (Map::new(), Map::new(), Map::new(), Map::new());
                for (k, (sb, si)) in b.channels.iter().zip(&i.channels).enumerate() {
                    let key = format!("{}_{}", sb.channel.key(), sb.unit.replace('/', "p"));
                    rb.insert(key.clone(), json!(sb.rms));
                    ra.insert(key.clone(), json!(si.rms));
                    rn.insert(key.clone(), json!(fl[k]));
                    rg.insert(key, if sb.rms > 0.0 { json!(1.0 - si.rms / sb.rms) } else { Value::Null });
                }
                before.insert(name.clone(), Value::Object(rb));
                after.insert(name.clone(), Value::Object(ra));
                noise.insert(name.clone(), Value::Object(rn));
                closed.insert(name.clone(), Value::Object(rg));
                let source = if measured.velocity_from_positions { m } else { measured };
                let data_measures = RecordMeasures::of(&measured_record(base, source, &source.orders()));
                let side = |c: &Result<Comparison, String>| {
                    c.as_ref().map(|c| side_by_side(&data_measures, &c.measures_simulated)).unwrap_or_default()
                };
                let (bm, im) = (side(&wb), side(&wi));
                let ms: Vec<Value> = bm
                    .iter()
                    .map(|p| {
                        let imp = im.iter().find(|q| q.measure == p.measure).and_then(|q| q.simulated);
                        json!({"measure": p.measure, "unit": p.unit, "data": p.measured, "baseline": p.simulated, "improved": imp})
                    })
                    .collect();
                measures.insert(name, json!(ms));
                if b.replay.end_reason != "duration" || i.replay.end_reason != "duration" {
                    errors.push(json!({"run": m.file, "baseline_end": b.replay.end_reason, "improved_end": i.replay.end_reason}));
                }
            }
            (b, i) => errors.push(json!({"run": m.file, "baseline": b.err(), "improved": i.err()})),
        }
    }
    // Replay validation (DISCOVERY.md step 8): did heading or yaw-rate RMS grow anywhere?
    let mut grew = Vec::new();
    for (run, ch) in &before {
        for k in ["heading_deg", "yaw_rate_degps"] {
            if let (Some(b), Some(a)) = (ch[k].as_f64(), after.get(run).and_then(|x| x[k].as_f64()))
                && a > b
            {
                grew.push(json!({"run": run, "channel": k, "rms_before": b, "rms_after": a}));
            }
        }
    }
    let mut out = Map::new();
    out.insert("replay_validation".into(), json!({"heading_or_yaw_rate_rms_grew": !grew.is_empty(), "where": grew}));
    out.insert("rms_before".into(), Value::Object(before));
    out.insert("rms_after".into(), Value::Object(after));
    out.insert("noise_rms".into(), Value::Object(noise));
    out.insert("gap_closed".into(), Value::Object(closed));
    out.insert("measures".into(), Value::Object(measures));
    if !errors.is_empty() {
        out.insert("replay_notes".into(), json!(errors));
    }
    out
}
