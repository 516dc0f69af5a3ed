//! All the measures a record shows, as one flat map with the names of MODEL.md §11 in snake case
//! with units (`advance_m`, `advance_L`, `overshoots_deg`, `residual_rate_degps`, ...): what
//! `helmsman run --json` prints and what the snapshots keep.

use super::{pullouts, turning, zigzag};
use crate::sim::Record;
use serde_json::{Map, Value};

/// Which kind of manoeuvre the measures found.
pub fn summary(rec: &Record) -> Map<String, Value> {
    let mut out = Map::new();
    let mut put = |v: Value| {
        if let Value::Object(m) = v {
            for (k, v) in m {
                if !v.is_null() {
                    out.insert(k, v);
                }
            }
        }
    };
    let z = zigzag(rec).filter(|z| !z.overshoots_deg.is_empty() || z.unfinished_overshoot_deg.is_some());
    let t = turning(rec).filter(|t| t.advance_m.is_some());
    if let Some(t) = &t {
        put(serde_json::to_value(t).unwrap_or(Value::Null));
    }
    if let Some(z) = &z {
        put(serde_json::to_value(z).unwrap_or(Value::Null));
    }
    let pulls = pullouts(rec);
    if let Some(p) = pulls.first() {
        let mut m = Map::new();
        m.insert("residual_rate_degps".into(), p.residual_rate_degps.into());
        if pulls.len() > 1 {
            m.insert("residual_rates_degps".into(), pulls.iter().map(|p| p.residual_rate_degps).collect::<Vec<_>>().into());
        }
        put(Value::Object(m));
    }
    let max_heel = rec.samples.iter().map(|s| s.phi.abs()).fold(0.0, f64::max).to_degrees();
    out.insert("max_heel_deg".into(), max_heel.into());
    let kind = match (&t, &z) {
        (_, Some(_)) => "zigzag",
        (Some(_), None) => "turning",
        _ => "other",
    };
    out.insert("manoeuvre".into(), kind.into());
    out
}
