//! Plausibility warnings raised when a ship is loaded (MODEL.md §7).

use super::file::Formulation;
use super::ship::Ship;

/// One warning: a short key and a sentence a naval architect can act on.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Warning {
    pub key: &'static str,
    pub message: String,
}

/// Linear straight-line stability index C = Y'_v N'_r − N'_v (Y'_r − m'), with Y'_r the
/// coefficient of r' in the sway equation once the Coriolis term is moved to the force side:
/// the lumped thesis Y'_r − m'_x, or the pure MMG Y'_r − m'_x. C < 0 means course-unstable.
pub fn stability_index(ship: &Ship) -> f64 {
    let d = &ship.derivatives;
    let m_prime = ship.m_prime();
    let y_r_total = match ship.form {
        Formulation::Thesis => d.y_r,
        Formulation::Mmg => d.y_r - ship.m_x / (ship.half_rho_l_d() * ship.l),
    };
    d.y_v * d.n_r - d.n_v * (y_r_total - m_prime)
}

/// The warnings of MODEL.md §7 for the derivatives in use.
pub fn warnings(ship: &Ship) -> Vec<Warning> {
    let d = &ship.derivatives;
    let mut out = Vec::new();
    if d.y_vvv != 0.0 && d.y_v != 0.0 && d.y_vvv.signum() == -d.y_v.signum() {
        out.push(Warning {
            key: "y_vvv_sign",
            message: format!(
                "Y'_vvv = {:.4} has the opposite sign of Y'_v = {:.4}: the hull's sway force reverses at large drift (≈{:.0}°), a turn may run away; the thesis flips it (hull.corrections.y_vvv = -1)",
                d.y_vvv,
                d.y_v,
                (-d.y_v / d.y_vvv).abs().sqrt().asin().to_degrees()
            ),
        });
    }
    if d.y_v != 0.0 && (d.n_v / d.y_v).abs() > 0.6 {
        out.push(Warning {
            key: "sway_force_centre",
            message: format!(
                "|N'_v/Y'_v| = {:.2}: the sway-force centre lies beyond 0.6 L ahead of midship",
                (d.n_v / d.y_v).abs()
            ),
        });
    }
    if let Some(r) = &ship.roll
        && r.z_h_m < 0.0
    {
        out.push(Warning {
            key: "kg_below_half_draft",
            message: format!(
                "KG is {:.2} m below half the draft (z_H = {:.2} m): the lateral forces act above G, so the ship heels inward in a steady turn — check KG",
                -r.z_h_m, r.z_h_m
            ),
        });
    }
    let c = stability_index(ship);
    if c < -0.01 {
        out.push(Warning {
            key: "strongly_unstable",
            message: format!(
                "linear stability index Y'_v N'_r − N'_v (Y'_r − m') = {c:.4} < −0.01: strongly course-unstable"
            ),
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn keys(sets: &[(&str, &str)]) -> Vec<&'static str> {
        let sets: Vec<(String, String)> = sets.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
        let ship = Ship::load(Path::new("ships/otello_ballast.toml"), &sets).expect("the Otello");
        warnings(&ship).iter().map(|w| w.key).collect()
    }

    #[test]
    fn the_otello_as_shipped_raises_none_and_each_defect_its_own() {
        assert!(keys(&[]).is_empty(), "{:?}", keys(&[]));
        // The raw Lee estimate: Y'_vvv of the opposite sign of Y'_v (MODEL.md §7).
        assert!(keys(&[("hull.corrections.y_vvv", "1")]).contains(&"y_vvv_sign"));
        // G 1 m above the keel, below half the 7.9 m draft: z_H < 0, heel inward in a turn.
        assert_eq!(keys(&[("roll.kg_m", "1.0")]), vec!["kg_below_half_draft"]);
    }
}
