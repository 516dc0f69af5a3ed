//! Finding, naming and adding missing physics (DISCOVERY.md): measured runs in, the named effects
//! with fitted parameters, confidence intervals, the identifiability audit and the gap before and
//! after out.
//!
//! [`discover`] runs the stages in order; each lives in its own module:
//! - [`mod@estimate`]: states and derivatives from the measured motion (a smoother of known bandwidth);
//!   [`sensors`] and [`noise`]: the measured channels' noise and the residual's whitening.
//! - [`mod@library`]: the candidate effects and the inverse-dynamics residual; [`analysis`]: the
//!   fingerprints, the audit, least squares, ΔBIC, the fits and the bootstraps.
//! - [`residual`]: the gaps of the baseline and, at the end, what is left unexplained.
//! - [`selection`]: forward selection and stability selection; [`steady`]: a second look for a
//!   steady bias (rudder offset, yaw moment) through a wider smoother.
//! - [`guards`]: the interval rule, the replay guard and the equations' consistency
//!   ([`consistency`]); [`bias`]: the estimator's bias, measured on the fitted ship's replays.
//! - [`output_error`] and [`screens`]: fits to the open-loop replays ([`replay`]).
//! - [`report`]: the text report and plots; [`synth`]: the truth generator (a simulated trial
//!   with sensor noise); [`protocol`]: DISCOVERY.md's test protocol; [`calibrate`]: fitting named
//!   corrections to a table of trial results.

pub mod analysis;
pub mod bias;
pub mod calibrate;
pub mod consistency;
pub mod estimate;
pub mod guards;
pub mod library;
pub mod noise;
pub mod output_error;
pub mod protocol;
pub mod replay;
pub mod report;
pub mod residual;
pub mod rng;
pub mod screens;
pub mod selection;
pub mod sensors;
pub mod steady;
pub mod synth;

use crate::data::Measured;
use crate::model::Ship;
use analysis::{INCLUSION_MIN, Problem};
use estimate::{Estimate, estimate};
use guards::drop_unclear;
use library::{CHANNELS, Candidate, Propulsion, library};
use replay::floors_of;
use selection::{Selection, hold_unpaid_parameters, less, smoother_offset};
use sensors::{SensorNoise, noise_sigma};
use serde_json::{Map, Value, json};

pub use guards::{REPLAY_RESCUE_ITERATIONS, REPLAY_STEERING_COST_MAX, replay_steering_cost};
pub use replay::{replay_rms, resimulate};
pub(crate) use sensors::{SENSOR_CHANNELS, add_sensor_noise};

/// Budgets of one discovery: counts and a seed, never seconds.
#[derive(Debug, Clone)]
pub struct Options {
    /// Restrict the library to these keys (effect keys or `hull.corrections.NAME`).
    pub effects: Option<Vec<String>>,
    pub seed: u64,
    /// Most effects named.
    pub max_effects: usize,
    /// Resamples of the stability selection.
    pub selection_resamples: usize,
    /// Resamples of the confidence intervals.
    pub ci_resamples: usize,
    /// Levenberg–Marquardt iterations per fit.
    pub lm_iterations: usize,
    /// Levenberg–Marquardt iterations of the output-error refinement (0, the default: none).
    /// Off by default: it removes the smoother's bias on clean data (a 2 s steering delay
    /// fitted at 2.37 s is refined to 2.02 s), but an open-loop replay of runs with sensor
    /// noise carries the rudder noise into the heading, and on the protocol's nominal noise
    /// it helps as often as it hurts (see `output_error`).
    pub output_error_iterations: usize,
    /// Levenberg–Marquardt iterations of the output-error screen of the heel effects
    /// (`output_error::HEEL_EFFECTS`, see [`output_error::screen`]); 0 turns the screen off.
    pub output_error_screen_iterations: usize,
    /// Levenberg–Marquardt iterations of the steering screen, which reports (and never names)
    /// the steering effect the replays favour where the inverse dynamics leave the sway or yaw
    /// equation unexplained (see [`output_error::steering_screen`]); 0 turns it off, and so does
    /// `resimulate = false`.
    pub steering_screen_iterations: usize,
    /// Take the estimator's bias off the inverse-dynamics values (see [`bias`]).
    pub bias_correction: bool,
    /// Noisy replicates of the fitted ship's replays the bias is measured on, at most 64 (0: one
    /// replay without noise, which measures the smoother's bias alone).
    pub bias_replicates: usize,
    /// Look again for a steady bias through a wider smoother (see [`steady`]).
    pub steady_bias_look: bool,
    /// Take the smoother's own residual off the inverse-dynamics residual (see
    /// [`smoother_offset`]).
    pub smoother_offset: bool,
    /// Stop the selection where an equation's measured acceleration (an inertia error) explains
    /// the residual as well as the best next effect (the inertia rival, see [`selection::forward`]).
    pub inertia_rival: bool,
    /// Monte-Carlo replicates of the noise propagation (the whitening).
    pub noise_replicates: usize,
    /// Smoother half-width \[s\]; default 0.5 L/U0 ([`estimate::default_half_width`]).
    pub half_width_s: Option<f64>,
    /// Compute the re-simulations and measures, and the steering screen, which only reports
    /// (off in the protocol's inner loops and in the tests that judge only what is named).
    pub resimulate: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            effects: None,
            seed: 1,
            max_effects: 4,
            selection_resamples: 50,
            ci_resamples: 200,
            lm_iterations: 20,
            output_error_iterations: 0,
            output_error_screen_iterations: 4,
            steering_screen_iterations: 4,
            bias_correction: true,
            bias_replicates: BIAS_REPLICATES,
            steady_bias_look: true,
            smoother_offset: true,
            inertia_rival: true,
            noise_replicates: 2,
            half_width_s: None,
            resimulate: true,
        }
    }
}

/// One named effect.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Named {
    pub effect: String,
    /// The §10 parameter names with fitted values (and the held ones' values).
    pub params: Map<String, Value>,
    /// The fitted parameters' 95 % intervals.
    pub ci95: Map<String, Value>,
    /// Parameters held at their baseline value because the data did not pay for them
    /// ([`hold_unpaid_parameters`]); omitted when empty.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub held: Vec<String>,
    /// Fraction of the stability-selection resamples that select this effect.
    pub inclusion: f64,
    /// Fraction that select any member of its confusion set (what the 80 % rule is applied to).
    pub set_inclusion: f64,
    pub delta_bic: f64,
    pub confusion_set: Vec<String>,
    pub separating_manoeuvre: Option<String>,
    pub sentence: String,
    /// Internal parameter values (the fit's units).
    #[serde(skip)]
    pub values: Vec<f64>,
}

/// A selected effect not named because its fit ended on a bound of its range: the data want
/// more of it (or other than it) than the effect can give, so it has not been identified.
#[derive(Debug, Clone, serde::Serialize)]
pub struct AtBound {
    pub effect: String,
    /// The §10 parameter names with the values the fit ended at.
    #[serde(serialize_with = "pairs_as_map")]
    pub params: Vec<(String, f64)>,
    pub inclusion: f64,
}

fn pairs_as_map<S: serde::Serializer>(pairs: &[(String, f64)], s: S) -> Result<S::Ok, S::Error> {
    s.collect_map(pairs.iter().map(|(k, v)| (k, v)))
}

/// The result of `discover`.
#[derive(Debug, Clone)]
pub struct Discovery {
    pub report: Value,
    pub named: Vec<Named>,
    pub improved: Ship,
    /// The named effects as ship-file settings (dotted key, value): a caller writes the ship
    /// file's own text with them set ([`crate::model::ship::edit_ship_text`]), keeping its
    /// comments.
    pub overrides: Vec<(String, String)>,
    /// The candidates that passed ΔBIC in the full data but not the stability selection.
    pub rejected: Vec<(String, f64)>,
    /// The candidates selected whose fit ended on a bound of the effect's range.
    pub at_bound: Vec<AtBound>,
    /// Grid times of each fit run, the baseline's whitened residual (stacked, 4 per sample) and
    /// what each named effect explains of it (fingerprint × fitted change), for the plots.
    pub grid_t: Vec<Vec<f64>>,
    pub z_base: Vec<f64>,
    pub explained: Vec<(String, Vec<f64>)>,
}

/// Shortest run accepted, in L/U0 beyond the smoother's two half-widths.
pub const MIN_RUN_L_OVER_U: f64 = 3.0;
/// The rudder must move by at least this much \[deg\] for a run to show a manoeuvre.
pub const MIN_RUDDER_RANGE_DEG: f64 = 2.0;

/// The separating manoeuvre of a confusion set (DISCOVERY.md step 5).
pub fn separating_manoeuvre(set: &[String]) -> Option<String> {
    if set.len() < 2 {
        return None;
    }
    let has = |k: &str| set.iter().any(|s| s == k || (k == "hull" && s.starts_with("hull.corrections.")));
    let text = if has("rudder_offset") && has("yaw_moment") {
        "turning circles to both sides: a rudder bias scales with the rudder's inflow and a constant yaw moment with U², and the neutral helm differs between the sides"
    } else if has("wind") && has("current") {
        "a straight run on two opposite headings: a current drifts the track over ground without a force on the hull, a wind pushes and yaws it"
    } else if has("roll_coupling") && has("hull") {
        "heel variation: the same turn at two speeds or two loading conditions (heel ∝ U² and ∝ 1/GM), so the heel-induced yaw moment separates from the yaw-rate derivative"
    } else if has("roll_coupling") && (has("roll_lever") || has("roll_damping")) {
        "a roll decay or a rapid-rudder (pulse) run: the roll response separates damping and lever from heel-induced forces"
    } else if has("rudder_lift") && has("hull") {
        "zig-zags at two rudder angles (10°/10° and 20°/20°) and a turning circle: the rudder force scales with δ, the hull's with the drift and rate of turn it causes"
    } else if (has("hull.corrections.n_v") && has("hull.corrections.n_r"))
        || (has("hull.corrections.y_v") && has("hull.corrections.y_r"))
    {
        "turning circles at two rudder angles (10° and 35°): in a steady turn N'_v v' + N'_r r' (and Y'_v v' + Y'_r r') is one number, so a change of the v-derivative is taken up by the r-derivative in the ratio v'/r', and that ratio falls as the rudder angle grows"
    } else if has("steering_delay") {
        "a rapid-rudder (pulse) manoeuvre, recorded with the rudder order: a delay shifts the response against the measured rudder"
    } else if has("yaw_moment") || has("rudder_offset") {
        "turning circles and pull-outs to both sides: a bias shows as an asymmetry between the sides"
    } else {
        "manoeuvres that excite them differently: turning circles to both sides and zig-zags at two amplitudes, at two speeds"
    };
    Some(text.to_string())
}

/// Equation `c` (0..4: X, Y, N, K) of a residual stacked per sample.
fn channel_of(z: &[f64], c: usize) -> Vec<f64> {
    z.iter().skip(c).step_by(4).copied().collect()
}

fn rms(v: &[f64]) -> f64 {
    if v.is_empty() { 0.0 } else { (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt() }
}

/// Validates a run for discovery: long enough, with a manoeuvre in it.
pub fn check_run(ship: &Ship, m: &Measured, half_width_s: f64) -> Result<(), String> {
    let tr = &m.traces;
    let u0 = estimate::typical_speed(m).max(0.05);
    let need = 2.0 * half_width_s + MIN_RUN_L_OVER_U * ship.l / u0;
    if tr.len() < 20 || m.span_s() < need {
        return Err(format!(
            "{}: the run is too short to estimate anything: {:.1} s with {} samples; discovery needs at least {:.0} s ({} L/U0 beyond the smoother's two half-widths of {:.1} s) and 20 samples",
            m.file,
            m.span_s(),
            tr.len(),
            need,
            MIN_RUN_L_OVER_U,
            half_width_s
        ));
    }
    let (lo, hi) = tr.delta.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &d| (a.min(d), b.max(d)));
    if (hi - lo).to_degrees() < MIN_RUDDER_RANGE_DEG {
        return Err(format!(
            "{}: the measured file does not cover a manoeuvre of the ship: the rudder stays within {:.2}° (it must move by at least {MIN_RUDDER_RANGE_DEG}°); a straight run alone cannot show the ship's manoeuvring forces",
            m.file,
            (hi - lo).to_degrees()
        ));
    }
    if tr.n.iter().any(|n| !(*n > 0.0)) {
        return Err(format!(
            "{}: the propeller speed is not positive throughout; discovery needs a running propeller (the model is a forward-speed model)",
            m.file
        ));
    }
    if let Some(l) = m.lpp_m
        && (l - ship.l).abs() > crate::data::compare::RUN_LENGTH_TOLERANCE * ship.l
    {
        return Err(format!(
            "{}: the run is of a ship with L = {l} m, but {} has L = {} m: runs of different ships cannot be discovered together",
            m.file, ship.name, ship.l
        ));
    }
    Ok(())
}

/// Runs discovery on `fit` runs (validated on `holdout`) starting from `base`.
///
/// The stages of DISCOVERY.md in order, each in the module named beside it: estimate the states
/// and the noise ([`mod@estimate`], [`sensors`]), find the baseline's gaps ([`residual`]), audit the
/// library's fingerprints ([`analysis`]), select forward and confirm by resampling
/// ([`selection`]), look again for a steady bias ([`steady`]), judge the named set by the
/// interval rule, its replays and the equations' consistency ([`guards`]), take the estimator's
/// bias off ([`bias`]), refine and screen by output error ([`output_error`], [`screens`]), name
/// what is left with its intervals, report the unexplained residual ([`residual`]) and replay
/// the improved ship ([`replay`]).
pub fn discover(base: &Ship, fit: &[Measured], holdout: &[Measured], opt: &Options) -> Result<Discovery, String> {
    if fit.is_empty() {
        return Err("discovery needs at least one measured run".into());
    }
    let u0 = estimate::typical_speed(&fit[0]).max(0.05);
    let h = opt.half_width_s.unwrap_or_else(|| estimate::default_half_width(base, u0));
    check_runs(base, fit, holdout, h)?;
    let prop = Propulsion::of(base)?;
    let ests: Vec<Estimate> = fit.iter().map(|m| estimate(base, m, h)).collect();
    let SensorNoise { sigma, floors, models: noise_models } =
        noise_sigma(base, prop, fit, &ests, h, opt.noise_replicates, opt.seed);
    let pb = Problem { ests: &ests, prop, sigma };
    let starts = pb.run_starts();
    let z_base = pb.whitened(base);
    if !z_base.iter().all(|v| v.is_finite()) {
        return Err("the baseline model gives non-finite forces along the measured runs (is the measured speed far outside the ship's range?)".into());
    }
    let rho_base = analysis::ar1(&z_base, &starts);

    // Gaps of the baseline.
    let mut gap_list = Vec::new();
    for (k, (m, e)) in fit.iter().zip(&ests).enumerate() {
        let (s, n) = starts[k];
        gap_list.extend(residual::gaps(base, &m.file, e, &z_base[s * 4..(s + n) * 4], rho_base));
    }

    // Library and the audit at the baseline.
    let (mut cands, left_out) = library(base, opt.effects.as_deref());
    check_effects_option(opt, &cands, &left_out)?;
    // The selection judges the residual less the smoother's own (see [`smoother_offset`]); the
    // fits do not (the estimator's bias of the values is taken off by the bias correction).
    let offset = if opt.smoother_offset { smoother_offset(base, prop, fit, &ests, h, sigma) } else { Vec::new() };
    let mut g0 =
        analysis::fingerprints(&pb, base, &cands, &cands.iter().map(|c| c.base.clone()).collect::<Vec<_>>(), &z_base);
    let held_report = hold_unpaid_parameters(&mut cands, &mut g0, &less(&z_base, &offset), &starts);
    let ctx = Context::new(base, fit, opt, h, pb, noise_models, &cands, &z_base, &g0);
    let keys = &ctx.keys;

    // Forward selection and stability selection (DISCOVERY.md step 6).
    let selection = selection::forward(&ctx, &g0, &offset);
    let (inclusion, set_inclusion) = selection::stability(&ctx, &selection, &offset);
    let Selection {
        sel, delta_bic: dbic, change: sel_change, first_step: first_bic, inertia_rival, fit: sel_fit, ..
    } = selection;

    // Keep the selected effects that are stable; refit if some were dropped.
    // An effect whose fit ends on a bound of its range (e.g. a steering delay of 0 s, a factor
    // at its limit) has not been identified: the data want something the effect cannot give.
    let at_bound = |i: usize| cands[i].at_bound(&sel_fit.vals[i]);
    let kept: Vec<usize> = sel.iter().copied().filter(|&i| set_inclusion[i] >= INCLUSION_MIN && !at_bound(i)).collect();
    // Two reasons, reported apart: "unstable" for a selection the resamples do not repeat, "at a
    // bound" for one they repeat but whose fit the range stops (the MARIN roll coupling, selected
    // in every resample, was reported "unstable, inclusion 1.00").
    let rejected: Vec<(String, f64)> =
        sel.iter().filter(|&&i| set_inclusion[i] < INCLUSION_MIN).map(|&i| (keys[i].clone(), inclusion[i])).collect();
    let at_bound_fits: Vec<AtBound> = sel
        .iter()
        .filter(|&&i| at_bound(i))
        .map(|&i| AtBound {
            effect: keys[i].clone(),
            params: cands[i].physical(&sel_fit.vals[i]),
            inclusion: inclusion[i],
        })
        .collect();
    let rejected_at_bound: Vec<&str> = at_bound_fits.iter().map(|b| b.effect.as_str()).collect();
    let fit_kept = if kept.len() != sel.len() { ctx.refit(&kept) } else { sel_fit };
    let mut cur = Current { kept, fit: fit_kept, inclusion, set_inclusion, oe_half_widths: Vec::new() };

    // An effect whose 95 % interval holds its baseline value in every parameter is not named (see
    // [`drop_unclear`]). The rule judges the values the estimator's bias has been taken off, so
    // with the bias correction it is applied there, one effect at a time; without it, here, and
    // again whenever the consistency check has changed the set. (Judged on the uncorrected
    // values, the KVLCC2 model's N'_v × 1.1, selected with N'_r, was dropped in three seeds of
    // five as N'_v 0.96–0.99 next to N'_r about 0.88, the noise's tilt along the pair's
    // steady-turn direction, and the N'_r left alone was named in its place.)
    let mut rejected_by_interval = Vec::new();
    if !opt.bias_correction {
        rejected_by_interval = drop_unclear(&ctx, &mut cur.kept, &[], &mut cur.fit, usize::MAX, 1.0);
    }

    // A second look for a steady bias through a wider smoother (see `steady`), before the
    // replay guard, which then judges it as the last effect named.
    let (steady_named, steady_report) =
        if opt.steady_bias_look { steady::add_to(&ctx, &mut cur) } else { (None, Value::Null) };
    // The steady look's effect is judged by its own, wider smoother, not by the interval rule.
    let exempt: Vec<usize> = steady_named.iter().map(|s| s.0).collect();

    // Validation by replay (DISCOVERY.md step 8), then, for a set the guard's output-error
    // rescue has not refitted, the equations' consistency and the estimator's bias.
    let guard = guards::replay_guard(&ctx, &mut cur);
    let rescued = guard.rescued.is_some();
    let (consistency_checks, dropped) =
        if rescued { (Vec::new(), Vec::new()) } else { guards::cross_equation_consistency(&ctx, &mut cur, &exempt) };
    rejected_by_interval.extend(dropped);
    let correction = if opt.bias_correction && !rescued {
        bias::correct(&ctx, &mut cur, &exempt)
    } else {
        bias::Correction::default()
    };
    rejected_by_interval.extend(correction.dropped);

    // Output-error refinement of what was kept, and the output-error screen of the heel effects
    // the inverse dynamics cannot resolve (DISCOVERY.md step 7).
    let oe_report = if rescued { Value::Null } else { output_error::refine_named(&ctx, &mut cur) };
    let heel = screens::heel_screen(&ctx, &mut cur);

    // The named effects with their intervals.
    let delta_bic_of = |rank: usize, i: usize| match heel.named.iter().chain(&steady_named).find(|(k, _)| *k == i) {
        Some((_, d)) => *d,
        None => dbic.get(sel.iter().position(|&s| s == i).unwrap_or(rank)).copied().unwrap_or(f64::NAN),
    };
    let named = name_effects(&ctx, &cur, &correction.corrected, delta_bic_of);

    // What is left.
    let left = residual::what_is_left(&ctx, &cur);

    // Steering screen, report only (see `output_error::steering_screen`): where the sway or yaw
    // equation is left unexplained, what each steering effect alone would take to make the
    // replays steer like the runs, and how much evidence the runs hold for the best of them.
    let holdout_runs = std::cell::OnceCell::new();
    let holdout_runs = || holdout_runs.get_or_init(|| floors_of(base, holdout, h));
    let steering_equation =
        left.unexplained.iter().filter_map(|u| u["channel"].as_str()).find(|c| ["Y", "N"].contains(c));
    let steering_report = match steering_equation {
        Some(eq) if opt.resimulate && opt.steering_screen_iterations > 0 => screens::steering_screen_report(
            &cur.fit.ship,
            &cands,
            &cur.kept,
            eq,
            &ctx.replay_runs,
            holdout_runs(),
            opt.steering_screen_iterations,
        ),
        _ => Value::Null,
    };

    // The improved ship as a file.
    let mut overrides: Vec<(String, String)> = Vec::new();
    for n in &named {
        let c = cands.iter().find(|c| c.key == n.effect).expect("named from the library");
        overrides.extend(c.overrides(&n.values));
    }
    let base_text = toml::to_string(&base.file).map_err(|e| format!("cannot serialise the ship: {e}"))?;
    Ship::from_toml(&base.name, &base_text, &overrides)
        .map_err(|e| format!("the improved ship does not validate: {e}"))?;
    // The improved ship for the re-simulation: the fitted values exactly (the file round-trip
    // may clamp, e.g. a steering delay at 0).
    let improved = cur.fit.ship.clone();
    let (kept, vals) = (&cur.kept, &cur.fit.vals);
    let (inclusion, set_inclusion) = (&cur.inclusion, &cur.set_inclusion);

    let mut report = Map::new();
    report.insert("ship".into(), json!(base.name));
    report.insert("runs".into(), json!(fit.iter().map(|m| m.file.clone()).collect::<Vec<_>>()));
    report.insert("holdout_runs".into(), json!(holdout.iter().map(|m| m.file.clone()).collect::<Vec<_>>()));
    report.insert(
        "estimation".into(),
        json!({
            "smoother": "local cubic regression, tricube kernel",
            "half_width_s": h,
            "grid_step_s": ctx.dt_grid,
            "samples": ctx.pb.samples(),
            "residual_units": "accelerations u̇ [m/s²], v̇ [m/s²], ṙ [rad/s²], ṗ [rad/s²] (labelled X, Y, N, K)",
            "noise_sigma": CHANNELS.iter().zip(sigma).map(|(c, s)| (c.to_string(), json!(s))).collect::<Map<_, _>>(),
            "raw_noise_floor": fit.iter().zip(&floors).map(|(m, f)| json!({"run": m.file, "x_m": f[0], "y_m": f[1], "heading_deg": f[2].to_degrees(), "roll_deg": f[3].to_degrees(), "rudder_deg": f[4].to_degrees(), "rpm": f[5] * 60.0})).collect::<Vec<_>>(),
            "ar1_baseline": rho_base,
            "ar1_after": left.rho_after,
            "n_eff_baseline": analysis::n_eff(ctx.pb.samples() * 4, rho_base),
        }),
    );
    report.insert("library".into(), json!(keys));
    report.insert(
        "left_out".into(),
        json!(left_out.iter().map(|(k, r)| json!({"effect": k, "reason": r})).collect::<Vec<_>>()),
    );
    report.insert("gaps".into(), json!(gap_list));
    report.insert("audit".into(), serde_json::to_value(&ctx.audit).unwrap_or(Value::Null));
    report.insert("held_parameters".into(), json!(held_report));
    report.insert(
        "first_step_delta_bic".into(),
        json!(
            keys.iter()
                .zip(&first_bic)
                .filter(|(_, b)| b.is_finite())
                .map(|(k, b)| json!({"effect": k, "delta_bic": b}))
                .collect::<Vec<_>>()
        ),
    );
    report.insert(
        "selected".into(),
        json!(
            sel.iter()
                .zip(dbic.iter().zip(&sel_change))
                .map(|(&i, (d, change))| {
                    let change: Map<String, Value> =
                        CHANNELS.iter().zip(change).map(|(c, v)| (c.to_string(), json!(v))).collect();
                    json!({"effect": keys[i], "delta_bic": d, "inclusion": inclusion[i], "set_inclusion": set_inclusion[i], "channel_rss_change": change})
                })
                .collect::<Vec<_>>()
        ),
    );
    report.insert("inertia_rival".into(), inertia_rival.unwrap_or(Value::Null));
    // Whether the selection judged the residual less the smoother's own (false when it is off,
    // or when a replay failed or gave another grid than the run's).
    report.insert("smoother_offset".into(), json!(!offset.is_empty()));
    report.insert("rejected_at_bound".into(), json!(rejected_at_bound));
    report.insert("at_bound_fits".into(), json!(at_bound_fits));
    report.insert("rejected_by_interval".into(), json!(rejected_by_interval));
    report.insert(
        "replay_guard".into(),
        json!({"replay_steering_cost": guard.kept_cost, "limit": REPLAY_STEERING_COST_MAX}),
    );
    report.insert(
        "rejected_by_replay".into(),
        json!(
            guard
                .rejected
                .iter()
                .map(|(k, c)| json!({"effect": k, "replay_steering_cost": c, "limit": REPLAY_STEERING_COST_MAX}))
                .collect::<Vec<_>>()
        ),
    );
    report.insert("output_error".into(), oe_report);
    report.insert("bias_correction".into(), json!(correction.report));
    report.insert("steady_bias_look".into(), steady_report);
    report.insert(
        "output_error_screen".into(),
        json!({
            "effects": heel.effects,
            "named": heel.named.iter().map(|(i, _)| keys[*i].clone()).collect::<Vec<_>>(),
            "bias_correction": heel.correction,
            "skipped_for_unexplained": heel.skipped_for_unexplained,
        }),
    );
    report.insert("steering_screen".into(), steering_report);
    if let Some((before, after)) = guard.rescued {
        report.insert(
            "refitted_by_replay".into(),
            json!({"effects": kept.iter().map(|&i| keys[i].clone()).collect::<Vec<_>>(), "replay_steering_cost_before": before, "replay_steering_cost_after": after}),
        );
    }
    report.insert(
        "rejected_by_stability".into(),
        json!(rejected.iter().map(|(k, p)| json!({"effect": k, "inclusion": p})).collect::<Vec<_>>()),
    );
    report.insert(
        "inclusion".into(),
        json!(
            keys.iter()
                .zip(inclusion)
                .filter(|(_, p)| **p > 0.0)
                .map(|(k, p)| (k.clone(), json!(p)))
                .collect::<Map<_, _>>()
        ),
    );
    report.insert("named".into(), serde_json::to_value(&named).unwrap_or(Value::Null));
    report.insert("channel_consistency".into(), serde_json::to_value(&consistency_checks).unwrap_or(Value::Null));
    report.insert(
        "rejected_by_consistency".into(),
        json!(
            consistency_checks
                .iter()
                .filter(|c| !c.passes())
                .map(|c| json!({"effect": c.effect, "chi2": c.chi2, "dof": c.dof, "limit_per_dof": consistency::CHI2_PER_DOF_MAX}))
                .collect::<Vec<_>>()
        ),
    );
    report.insert("unexplained".into(), json!(left.unexplained));
    report.insert("residual".into(), json!(left.residual_rms));
    report.insert(
        "budgets".into(),
        json!({"seed": opt.seed, "max_effects": opt.max_effects, "selection_resamples": opt.selection_resamples, "ci_resamples": opt.ci_resamples, "lm_iterations": opt.lm_iterations, "output_error_iterations": opt.output_error_iterations, "output_error_screen_iterations": opt.output_error_screen_iterations, "steering_screen_iterations": opt.steering_screen_iterations, "noise_replicates": opt.noise_replicates, "block_samples": ctx.block}),
    );
    if opt.resimulate {
        let fit_part = resimulate(base, &improved, &ctx.replay_runs, fit);
        for (k, v) in fit_part {
            report.insert(k, v);
        }
        let hold_part = resimulate(base, &improved, holdout_runs(), holdout);
        report.insert("holdout".into(), Value::Object(hold_part));
    }
    let explained = kept
        .iter()
        .map(|&i| {
            let mut v = vec![0.0; z_base.len()];
            for (j, col) in g0[i].iter().enumerate() {
                let d = vals[i][j] - ctx.base_vals[i][j];
                for (a, g) in v.iter_mut().zip(col) {
                    *a += g * d;
                }
            }
            (keys[i].clone(), v)
        })
        .collect();
    let grid_t = ests.iter().map(|e| e.t.clone()).collect();
    Ok(Discovery {
        report: Value::Object(report),
        named,
        improved,
        overrides,
        rejected,
        at_bound: at_bound_fits,
        grid_t,
        z_base: z_base.clone(),
        explained,
    })
}

/// Every run checked for discovery ([`check_run`]), and no record given twice.
fn check_runs(base: &Ship, fit: &[Measured], holdout: &[Measured], h: f64) -> Result<(), String> {
    let all: Vec<&Measured> = fit.iter().chain(holdout).collect();
    for (k, m) in all.iter().enumerate() {
        check_run(base, m, h)?;
        if let Some(first) = all[..k].iter().find(|o| same_record(o, m)) {
            let role = |r: &Measured| if fit.iter().any(|f| std::ptr::eq(f, r)) { "fit" } else { "held-out" };
            return Err(format!(
                "{} ({} run) and {} ({} run) hold the same record: a run given twice is no new evidence, and a held-out run must not be one the fit saw",
                first.file,
                role(first),
                m.file,
                role(m)
            ));
        }
    }
    Ok(())
}

/// Each `--effects` key must be in the library (or left out of it for this ship, with a reason).
fn check_effects_option(opt: &Options, cands: &[Candidate], left_out: &[(String, String)]) -> Result<(), String> {
    for k in opt.effects.iter().flatten() {
        if !cands.iter().any(|c| &c.key == k) && !left_out.iter().any(|(l, _)| l == k) {
            return Err(format!(
                "--effects {k}: not in the library (the keys are {} and hull.corrections.NAME for the ship's derivatives; test_roll_rate_yaw is deliberately not in it)",
                library::EFFECT_KEYS.join(", ")
            ));
        }
    }
    Ok(())
}

/// The named effects in the order they were named, with their 95 % intervals: the block
/// bootstrap of the linearised fit at the solution (widened for the replicates' mean where the
/// values are bias-corrected, `corrected`), covering the output-error interval where a stage
/// fitted by output error. `delta_bic_of(rank, candidate)` is each one's ΔBIC.
fn name_effects(
    ctx: &Context,
    cur: &Current,
    corrected: &[usize],
    delta_bic_of: impl Fn(usize, usize) -> f64,
) -> Vec<Named> {
    let (cands, vals) = (ctx.cands, &cur.fit.vals);
    let widen = bias::interval_scale(ctx.opt.bias_replicates);
    let offsets = analysis::interval_offsets(
        &cur.fit.jac,
        &cur.fit.z,
        &ctx.starts,
        ctx.block,
        ctx.opt.seed,
        ctx.opt.ci_resamples,
    );
    let mut named = Vec::new();
    let mut col = 0;
    for (rank, &i) in cur.kept.iter().enumerate() {
        let c = &cands[i];
        let np = c.params.len();
        let mut lo_hi = Vec::new();
        let scale = if corrected.contains(&i) { widen } else { 1.0 };
        for j in 0..np {
            let (to_lo, to_hi) = offsets.get(col + j).map_or((0.0, 0.0), |&(lo, hi)| (scale * lo, scale * hi));
            let (mut lo, mut hi) = (vals[i][j] + to_lo, vals[i][j] + to_hi);
            // After an output-error refinement the interval also covers the refinement's own
            // (autocorrelation-inflated) Gauss–Newton interval: the bootstrap saw only the
            // inverse-dynamics estimator.
            if let Some(Some(w)) = cur.oe_half_widths.get(col + j) {
                lo = lo.min(vals[i][j] - w);
                hi = hi.max(vals[i][j] + w);
            }
            lo_hi.push((lo, hi));
        }
        col += np;
        let phys = c.physical(&vals[i]);
        // Intervals in physical units: map the corners (componentwise for wind and current).
        let mut ci = Map::new();
        if c.key == "wind" || c.key == "current" {
            let mut speeds = Vec::new();
            let mut dirs = Vec::new();
            for a in [lo_hi[0].0, lo_hi[0].1] {
                for b in [lo_hi[1].0, lo_hi[1].1] {
                    let p = c.physical(&[a, b]);
                    speeds.push(p[0].1);
                    dirs.push(p[1].1);
                }
            }
            let dir0 = phys[1].1;
            let dev: Vec<f64> = dirs.iter().map(|d| ((d - dir0 + 540.0).rem_euclid(360.0)) - 180.0).collect();
            ci.insert(
                phys[0].0.clone(),
                json!([
                    speeds.iter().copied().fold(f64::INFINITY, f64::min),
                    speeds.iter().copied().fold(0.0, f64::max)
                ]),
            );
            ci.insert(
                phys[1].0.clone(),
                json!([dir0 + dev.iter().copied().fold(0.0, f64::min), dir0 + dev.iter().copied().fold(0.0, f64::max)]),
            );
        } else {
            for (j, p) in c.params.iter().enumerate() {
                ci.insert(p.name.to_string(), json!([lo_hi[j].0, lo_hi[j].1]));
            }
        }
        let params: Map<String, Value> = phys.iter().map(|(n, v)| (n.clone(), json!(v))).collect();
        let set = analysis::confusion_set(i, &ctx.audit.cos, &ctx.keys);
        let sentence = format!(
            "{}: {}",
            c.key,
            phys.iter()
                .map(|(n, v)| {
                    let r = ci
                        .get(n)
                        .and_then(|x| x.as_array())
                        .map(|a| (a[0].as_f64().unwrap_or(0.0), a[1].as_f64().unwrap_or(0.0)));
                    match r {
                        Some((a, b)) => format!("{n} = {v:.4} (95 % {a:.4} … {b:.4})"),
                        None if c.held.iter().any(|(h, _)| h == n) => format!("{n} = {v:.4} (held)"),
                        None => format!("{n} = {v:.4}"),
                    }
                })
                .collect::<Vec<_>>()
                .join(", ")
        );
        named.push(Named {
            effect: c.key.clone(),
            params,
            ci95: ci,
            inclusion: cur.inclusion[i],
            set_inclusion: cur.set_inclusion[i],
            delta_bic: delta_bic_of(rank, i),
            separating_manoeuvre: separating_manoeuvre(&set),
            confusion_set: set,
            sentence,
            held: c.held.iter().map(|(n, _)| n.to_string()).collect(),
            values: vals[i].clone(),
        });
    }
    named
}

/// Whether two measured runs are the same record (the same samples of time, track, heading and
/// rudder), whatever their files are called.
fn same_record(a: &Measured, b: &Measured) -> bool {
    let (x, y) = (&a.traces, &b.traces);
    x.t == y.t && x.x == y.x && x.y == y.y && x.psi == y.psi && x.delta == y.delta
}

/// A fit of some of the library's effects: the values of every candidate (the baseline's for
/// those not fitted), the ship they make, its whitened residual and the Jacobian columns of the
/// fitted parameters there.
#[derive(Debug, Clone)]
pub(crate) struct SetFit {
    pub vals: Vec<Vec<f64>>,
    pub ship: Ship,
    pub z: Vec<f64>,
    pub jac: Vec<Vec<f64>>,
}

/// The named set as each stage after the selection leaves it.
pub(crate) struct Current {
    /// The candidates kept, in the order they were named.
    pub kept: Vec<usize>,
    pub fit: SetFit,
    /// Each candidate's inclusion (the fraction of resamples that select it), and its
    /// confusion set's (what the 80 % rule is applied to).
    pub inclusion: Vec<f64>,
    pub set_inclusion: Vec<f64>,
    /// The output-error 95 % half-widths of the kept effects' parameters, in their order, where
    /// a stage fitted them by output error (the intervals then cover them, see [`name_effects`]).
    pub oe_half_widths: Vec<Option<f64>>,
}

/// What the stages of [`discover`] share and none of them changes: the baseline and the fit
/// runs, the inverse-dynamics problem, the library with its baseline values and audit, and the
/// budgets.
pub(crate) struct Context<'a> {
    pub base: &'a Ship,
    /// The fit runs.
    pub fit: &'a [Measured],
    pub opt: &'a Options,
    /// The smoother's half-width \[s\].
    pub h: f64,
    pub pb: Problem<'a>,
    /// Each fit run's noise models of the measured channels, which the replicates draw from.
    pub noise_models: Vec<[noise::NoiseModel; SENSOR_CHANNELS]>,
    /// Each run's first sample and sample count in the stacked residual, and every sample.
    pub starts: Vec<(usize, usize)>,
    pub all_rows: Vec<usize>,
    /// The library (its separable effects reduced to what the data pay for) and its keys.
    pub cands: &'a [Candidate],
    pub keys: Vec<String>,
    /// Each candidate's parameter values at the baseline.
    pub base_vals: Vec<Vec<f64>>,
    /// The baseline's whitened residual.
    pub z_base: &'a [f64],
    /// The identifiability audit at the baseline, and each candidate's confusion set as indices.
    pub audit: analysis::Audit,
    pub set_members: Vec<Vec<usize>>,
    /// The estimation grid's step \[s\] and the bootstraps' block length \[samples\].
    pub dt_grid: f64,
    pub block: usize,
    /// The fit runs as the replays see them, with their noise floors ([`floors_of`]).
    pub replay_runs: Vec<(Measured, [f64; 7])>,
}

impl<'a> Context<'a> {
    #[allow(clippy::too_many_arguments)]
    fn new(
        base: &'a Ship,
        fit: &'a [Measured],
        opt: &'a Options,
        h: f64,
        pb: Problem<'a>,
        noise_models: Vec<[noise::NoiseModel; SENSOR_CHANNELS]>,
        cands: &'a [Candidate],
        z_base: &'a [f64],
        g0: &[Vec<Vec<f64>>],
    ) -> Self {
        let starts = pb.run_starts();
        let all_rows = (0..pb.samples()).collect();
        let base_vals = cands.iter().map(|c| c.base.clone()).collect();
        let audit = analysis::audit(cands, g0);
        let keys: Vec<String> = cands.iter().map(|c| c.key.clone()).collect();
        let set_members = (0..cands.len())
            .map(|i| {
                analysis::confusion_set(i, &audit.cos, &keys)
                    .iter()
                    .filter_map(|k| keys.iter().position(|x| x == k))
                    .collect()
            })
            .collect();
        let dt_grid = analysis::grid_step(pb.ests);
        let block = analysis::bootstrap_block(base, dt_grid);
        let replay_runs = floors_of(base, fit, h);
        Context {
            base,
            fit,
            opt,
            h,
            pb,
            noise_models,
            starts,
            all_rows,
            cands,
            keys,
            base_vals,
            z_base,
            audit,
            set_members,
            dt_grid,
            block,
            replay_runs,
        }
    }

    /// The effects `kept` fitted anew from their baseline values by the inverse dynamics (the
    /// baseline's values for the others; no Jacobian, and `z_base`, when nothing is kept).
    fn refit(&self, kept: &[usize]) -> SetFit {
        let mut vals = self.base_vals.clone();
        let mut ship = self.base.clone();
        if kept.is_empty() {
            return SetFit { vals, ship, z: self.z_base.to_vec(), jac: Vec::new() };
        }
        let set: Vec<&Candidate> = kept.iter().map(|&i| &self.cands[i]).collect();
        let x0: Vec<Vec<f64>> = kept.iter().map(|&i| self.base_vals[i].clone()).collect();
        let (x, z, jac) = analysis::lm_fit(&self.pb, self.base, &set, &x0, self.opt.lm_iterations);
        for (k, &i) in kept.iter().enumerate() {
            vals[i] = x[k].clone();
            self.cands[i].apply_in_place(&mut ship, self.base, &vals[i]);
        }
        SetFit { vals, ship, z, jac }
    }

    /// The kept candidates of `cur` and their current values, as the fits take them.
    fn kept_set(&self, cur: &Current) -> (Vec<&'a Candidate>, Vec<Vec<f64>>) {
        (
            cur.kept.iter().map(|&i| &self.cands[i]).collect(),
            cur.kept.iter().map(|&i| cur.fit.vals[i].clone()).collect(),
        )
    }

    /// The inverse-dynamics problem of other estimates (replays of the fit runs) with the fit
    /// runs' thrust factors and noise levels.
    fn problem_on<'b>(&self, ests: &'b [Estimate]) -> Problem<'b> {
        Problem { ests, prop: self.pb.prop, sigma: self.pb.sigma }
    }

    /// The state estimates of simulated runs (replays), if every run is long enough to give some.
    fn estimates_of(&self, runs: &[Measured]) -> Option<Vec<Estimate>> {
        let ests: Vec<Estimate> = runs.iter().map(|m| estimate(self.base, m, self.h)).collect();
        ests.iter().all(|x| x.len() > 2).then_some(ests)
    }
}

/// Noisy replicates the estimator's bias is measured on by default (see [`bias`]): a count, so
/// that the result never depends on the machine; the correction's own noise is then a third of
/// the estimate's spread (1/√8).
pub const BIAS_REPLICATES: usize = 8;

/// Levenberg–Marquardt iterations of each bias replicate's refit: it starts at the fitted
/// values, which the estimator's bias moves by a few per cent, so a few iterations converge.
pub const BIAS_LM_ITERATIONS: usize = 5;

#[cfg(test)]
mod tests {
    use super::*;

    /// The manoeuvre named for a linear-derivative pair rests on the drift-to-rate ratio v'/r'
    /// of a steady turn changing with the rudder angle; on the KVLCC2 model it does, by more
    /// than a fifth between 10° and 35° (0.52 against 0.38 as measured).
    #[test]
    fn steady_turn_drift_to_rate_ratio_falls_with_the_rudder_angle() {
        let ship = Ship::load(std::path::Path::new("ships/kvlcc2_model.toml"), &[]).expect("the KVLCC2 model");
        let ratio = |deg: f64| {
            // Three circles at model scale (one takes about 130 s at 10°).
            let cfg = crate::sim::RunConfig { duration_s: 400.0, ..Default::default() };
            let rec = crate::sim::run(&ship, &mut crate::sim::FixedRudder(deg.to_radians()), &cfg).expect("a turn");
            let s = rec.samples.last().expect("samples");
            (s.v / s.speed) / (s.r * ship.l / s.speed)
        };
        let (small, large) = (ratio(10.0), ratio(35.0));
        assert!(small < 0.0 && large < 0.0, "v' and r' of opposite signs: {small}, {large}");
        assert!(small.abs() > 1.2 * large.abs(), "v'/r' at 10°: {small}, at 35°: {large}");
        let pair = ["hull.corrections.n_v".to_string(), "hull.corrections.n_r".to_string()];
        assert!(separating_manoeuvre(&pair).expect("a pair has one").contains("two rudder angles"));
    }
}
