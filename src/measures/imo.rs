//! IMO manoeuvrability criteria (IMO MSC.137(76) "Standards for ship manoeuvrability" §5.3;
//! MODEL.md §11). The zig-zag limits depend on L/V at full scale, in seconds.

use super::{TurningMeasures, ZigzagMeasures};
use crate::sim::record::Record;
use serde::Serialize;

/// Advance limit, MSC.137(76) §5.3.1.1 \[L\].
pub const ADVANCE_LIMIT_L: f64 = 4.5;
/// Tactical diameter limit, MSC.137(76) §5.3.1.1 \[L\].
pub const TACTICAL_DIAMETER_LIMIT_L: f64 = 5.0;
/// Initial turning limit with 10° rudder, MSC.137(76) §5.3.2 \[L\].
pub const INITIAL_TURNING_LIMIT_L: f64 = 2.5;
/// 20°/20° zig-zag first overshoot limit, MSC.137(76) §5.3.3.2 \[deg\].
pub const ZIGZAG20_FIRST_OVERSHOOT_LIMIT_DEG: f64 = 25.0;

/// L/V at full scale \[s\] (MSC.137(76) §5.3.3): L_full = λ L, V_full = √λ V (Froude scaling), so
/// L/V = √λ L / V. A scale that is not positive is taken as 1 (a full-scale record).
pub fn length_over_speed_full_scale_s(lpp_m: f64, speed_mps: f64, scale: f64) -> f64 {
    let scale = if scale > 0.0 { scale } else { 1.0 };
    (lpp_m * scale) / (speed_mps * scale.sqrt())
}

/// 10°/10° zig-zag first overshoot limit \[deg\] (MSC.137(76) §5.3.3.1.1): 10° if L/V < 10 s,
/// 20° if L/V ≥ 30 s, else 5 + ½ L/V.
pub fn zigzag10_first_overshoot_limit_deg(l_over_v_s: f64) -> f64 {
    if l_over_v_s < 10.0 {
        10.0
    } else if l_over_v_s >= 30.0 {
        20.0
    } else {
        5.0 + 0.5 * l_over_v_s
    }
}

/// 10°/10° zig-zag second overshoot limit \[deg\] (MSC.137(76) §5.3.3.1.2): 25° if L/V < 10 s,
/// 40° if L/V ≥ 30 s, else 17.5 + 0.75 L/V.
pub fn zigzag10_second_overshoot_limit_deg(l_over_v_s: f64) -> f64 {
    if l_over_v_s < 10.0 {
        25.0
    } else if l_over_v_s >= 30.0 {
        40.0
    } else {
        17.5 + 0.75 * l_over_v_s
    }
}

/// One criterion: the measured value against its limit (pass: value ≤ limit).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Criterion {
    /// `advance`, `tactical_diameter`, `initial_turning`, `zigzag10_first_overshoot`,
    /// `zigzag10_second_overshoot`, `zigzag20_first_overshoot`.
    pub name: &'static str,
    pub value: f64,
    pub limit: f64,
    /// `L` or `deg`.
    pub unit: &'static str,
    pub pass: bool,
}

impl Criterion {
    fn new(name: &'static str, value: f64, limit: f64, unit: &'static str) -> Self {
        Criterion { name, value, limit, unit, pass: value.is_finite() && value <= limit }
    }
}

/// Collects the criteria that the available measures allow; a measure that is missing (the
/// turn did not reach 90°, the zig-zag has one overshoot only) adds no criterion, unless the
/// builder is [`CriteriaBuilder::requiring_all`].
#[derive(Debug, Clone, PartialEq)]
pub struct CriteriaBuilder {
    l_over_v_s: f64,
    criteria: Vec<Criterion>,
    require_all: bool,
}

impl CriteriaBuilder {
    /// For a ship of length `lpp_m` at test speed `speed_mps`, model scale `scale` (1 at full
    /// scale).
    pub fn new(lpp_m: f64, speed_mps: f64, scale: f64) -> Self {
        CriteriaBuilder {
            l_over_v_s: length_over_speed_full_scale_s(lpp_m, speed_mps, scale),
            criteria: Vec::new(),
            require_all: false,
        }
    }

    /// Every criterion of a manoeuvre is added, a missing measure as not measured (value NaN,
    /// failed): a verdict over the standard set must not pass a ship whose turn ran away before
    /// 90° (the live verdict of the workbench, on a run still going, leaves them out instead).
    pub fn requiring_all(mut self) -> Self {
        self.require_all = true;
        self
    }

    /// With L, the approach speed and the scale of a record.
    pub fn for_record(rec: &Record) -> Self {
        Self::new(rec.lpp_m, rec.approach_speed_mps, rec.scale)
    }

    /// L/V at full scale \[s\].
    pub fn l_over_v_s(&self) -> f64 {
        self.l_over_v_s
    }

    fn push(mut self, name: &'static str, value: Option<f64>, limit: f64, unit: &'static str) -> Self {
        match value {
            Some(v) => self.criteria.push(Criterion::new(name, v, limit, unit)),
            None if self.require_all => self.criteria.push(Criterion::new(name, f64::NAN, limit, unit)),
            None => {}
        }
        self
    }

    /// Advance and tactical diameter of a turning circle (MSC.137(76) §5.3.1).
    pub fn turning(self, m: &TurningMeasures) -> Self {
        self.turning_of(Some(m))
    }

    /// [`Self::turning`] of measures that may be missing altogether (a run that ended first).
    pub fn turning_of(self, m: Option<&TurningMeasures>) -> Self {
        self.push("advance", m.and_then(|m| m.advance_L), ADVANCE_LIMIT_L, "L").push(
            "tactical_diameter",
            m.and_then(|m| m.tactical_diameter_L),
            TACTICAL_DIAMETER_LIMIT_L,
            "L",
        )
    }

    /// First and second overshoot of a 10°/10° zig-zag (§5.3.3.1) and the initial turning
    /// distance from it (§5.3.2, 10° rudder).
    pub fn zigzag10(self, m: &ZigzagMeasures) -> Self {
        self.zigzag10_of(Some(m))
    }

    /// [`Self::zigzag10`] of measures that may be missing altogether.
    pub fn zigzag10_of(self, m: Option<&ZigzagMeasures>) -> Self {
        let lv = self.l_over_v_s;
        self.push("initial_turning", m.and_then(|m| m.initial_turning_L), INITIAL_TURNING_LIMIT_L, "L")
            .push(
                "zigzag10_first_overshoot",
                m.and_then(|m| m.overshoots_deg.first().copied()),
                zigzag10_first_overshoot_limit_deg(lv),
                "deg",
            )
            .push(
                "zigzag10_second_overshoot",
                m.and_then(|m| m.overshoots_deg.get(1).copied()),
                zigzag10_second_overshoot_limit_deg(lv),
                "deg",
            )
    }

    /// First overshoot of a 20°/20° zig-zag (§5.3.3.2).
    pub fn zigzag20(self, m: &ZigzagMeasures) -> Self {
        self.zigzag20_of(Some(m))
    }

    /// [`Self::zigzag20`] of measures that may be missing altogether.
    pub fn zigzag20_of(self, m: Option<&ZigzagMeasures>) -> Self {
        self.push(
            "zigzag20_first_overshoot",
            m.and_then(|m| m.overshoots_deg.first().copied()),
            ZIGZAG20_FIRST_OVERSHOOT_LIMIT_DEG,
            "deg",
        )
    }

    pub fn build(self) -> Vec<Criterion> {
        self.criteria
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measures::Side;

    const KNOT: f64 = 1852.0 / 3600.0;

    fn limits(lpp_m: f64, kn: f64) -> (f64, f64) {
        let lv = length_over_speed_full_scale_s(lpp_m, kn * KNOT, 1.0);
        (zigzag10_first_overshoot_limit_deg(lv), zigzag10_second_overshoot_limit_deg(lv))
    }

    fn assert_limits(lpp_m: f64, kn: f64, first: f64, second: f64) {
        let (a, b) = limits(lpp_m, kn);
        assert!((a - first).abs() < 0.1 && (b - second).abs() < 0.1, "{lpp_m} m at {kn} kn: {a:.2}°, {b:.2}°");
    }

    /// DATA.md §1, the thesis' Tables 6, 9 and 12.
    #[test]
    fn thesis_zigzag_limits() {
        assert_limits(190.5, 17.3, 15.7, 33.6); // Otello
        assert_limits(190.5, 20.3, 14.1, 31.2); // Aida
        assert_limits(220.5, 13.8, 20.0, 40.0); // Faust
    }

    #[test]
    fn limits_are_continuous_and_clamped() {
        for lv in [10.0, 30.0] {
            assert!(
                (zigzag10_first_overshoot_limit_deg(lv - 1e-9) - zigzag10_first_overshoot_limit_deg(lv)).abs() < 1e-6
            );
            assert!(
                (zigzag10_second_overshoot_limit_deg(lv - 1e-9) - zigzag10_second_overshoot_limit_deg(lv)).abs() < 1e-6
            );
        }
        assert_eq!(zigzag10_first_overshoot_limit_deg(5.0), 10.0);
        assert_eq!(zigzag10_second_overshoot_limit_deg(50.0), 40.0);
    }

    #[test]
    fn model_scale_uses_full_scale_l_over_v() {
        // The 7 m KVLCC2 at 1.179 m/s, λ = 45.714, is the 320 m ship at 7.97 m/s (15.5 kn).
        let model = length_over_speed_full_scale_s(7.0, 1.179, 45.714);
        let full = length_over_speed_full_scale_s(7.0 * 45.714, 1.179 * 45.714f64.sqrt(), 1.0);
        assert!((model - full).abs() < 1e-9 && (model - 40.14).abs() < 0.01, "{model}");
    }

    #[test]
    fn builder_checks_available_measures() {
        let zz = ZigzagMeasures {
            first_side: Side::Starboard,
            rudder_deg: 10.0,
            execute_times_s: vec![0.0, 20.0, 50.0],
            check_angles_deg: vec![10.0, 10.0],
            overshoots_deg: vec![16.0],
            overshoot_times_s: vec![30.0],
            unfinished_overshoot_deg: Some(30.0),
            period_s: Some(50.0),
            time_to_second_execute_s: Some(20.0),
            initial_turning_m: Some(210.0),
            initial_turning_L: Some(1.1),
            time_to_10deg_s: Some(20.0),
            first_inward_heel_deg: Some(0.5),
        };
        let c = CriteriaBuilder::new(190.5, 17.3 * KNOT, 1.0).zigzag10(&zz).zigzag20(&zz).build();
        let names: Vec<&str> = c.iter().map(|c| c.name).collect();
        assert_eq!(names, ["initial_turning", "zigzag10_first_overshoot", "zigzag20_first_overshoot"]);
        assert!(c[0].pass);
        assert!(!c[1].pass, "16° > 15.7°: {:?}", c[1]);
        assert!(c[2].pass);
    }
}
