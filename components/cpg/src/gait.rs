//! Inter-leg connection weights w_ij (weight of leg j's neuron outputs into leg i's neurons of the same kind),
//! legs indexed LF, LH, RF, RH as in the papers.
//!
//! The Tekken tables (seed 003 Tables 2–3, seed 001 Table 2) give w_{13,31,24,42} (contralateral, both ways),
//! w_{21,43} (fore → hind) and w_{12,34} (hind → fore). Every network here is left/right symmetric, so four numbers
//! describe it: [`Weights::girdle`].

use serde::{Deserialize, Serialize};
use spinal_msgs::Leg;
use spinal_params::{Key, KeyError};

/// w[i][j]: from leg j into leg i.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Weights(pub [[f64; 4]; 4]);

/// The gaits a network can be built for (seed 000 Fig. 4, seed 003 Fig. 3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Gait {
    Trot,
    Pace,
    Walk,
    Pronk,
    Bound,
}

impl Weights {
    pub const ZERO: Weights = Weights([[0.0; 4]; 4]);

    /// A left/right symmetric network: `contralateral` between LF–RF and LH–RH (both ways), `fore_to_hind` into
    /// LH from LF and into RH from RF, `hind_to_fore` the reverse, `diagonal` between LF–RH and LH–RF (both ways).
    pub fn girdle(contralateral: f64, fore_to_hind: f64, hind_to_fore: f64, diagonal: f64) -> Self {
        let mut w = [[0.0; 4]; 4];
        for leg in Leg::ALL {
            let i = leg.index();
            w[i][leg.contralateral().index()] = contralateral;
            w[i][leg.diagonal().index()] = diagonal;
            let from_ipsi = if leg.is_fore() {
                hind_to_fore
            } else {
                fore_to_hind
            };
            w[i][leg.ipsilateral().index()] = from_ipsi;
        }
        Weights(w)
    }

    pub fn from_leg(&self, to: Leg, from: Leg) -> f64 {
        self.0[to.index()][from.index()]
    }

    /// Tekken walk/trot/free gait, seed 003 Table 2 (identical in seed 001 Table 2 for Tekken2).
    pub fn tekken_walking() -> Self {
        Self::girdle(-2.0, -0.57, 0.0, 0.0)
    }

    /// Tekken bound, seed 003 Table 3.
    pub fn tekken_bound() -> Self {
        Self::girdle(1.0, -1.0, 0.0, 0.0)
    }

    /// Networks for Patrush (seed 000 Fig. 4; its appendix values are lost in our copy, so the weights are
    /// chosen: strong couplings inside the pairs that move together or alternate, see components/PROVENANCE.md).
    pub fn patrush(gait: Gait) -> Self {
        match gait {
            // Diagonal pairs in phase, lateral pairs in antiphase.
            Gait::Trot => Self::girdle(-0.5, -0.5, -0.5, 0.0),
            // Ipsilateral pairs in phase, contralateral in antiphase.
            Gait::Pace => Self::girdle(-0.5, 0.5, 0.5, 0.0),
            Gait::Pronk => Self::girdle(0.5, 0.5, 0.5, 0.0),
            // Fore pair and hind pair each in phase (strong), fore against hind weak: started in phase, the
            // network drifts slowly to the bound (seed 000 §4.3 (b)).
            Gait::Bound => Self::girdle(1.0, -0.1, -0.1, 0.0),
            Gait::Walk => Self::walk(),
        }
    }

    /// A four-beat lateral-sequence walk: contralateral legs in antiphase and each hind leg a quarter cycle ahead
    /// of the ipsilateral fore leg.
    ///
    /// Symmetric fore↔hind couplings only ever select a phase difference of 0 or ½; an inhibitory fore → hind
    /// weight with an excitatory hind → fore one of about the same size cancels the odd part of the interaction
    /// and leaves the quarter cycle. The exact ratio (−0.38 / +0.58) was tuned for the oscillator shape
    /// τ'/τ = 3, a = 2, β = 2.5 of the Patrush presets.
    pub fn walk() -> Self {
        Self::girdle(-0.5, -0.38, 0.58, 0.0)
    }

    pub fn validate(&self, key: &Key, field: &str) -> Result<(), KeyError> {
        for (i, row) in self.0.iter().enumerate() {
            for (j, w) in row.iter().enumerate() {
                let name = format!("{field}[{i}][{j}]");
                key.in_range(&name, *w, -10.0, 10.0)?;
                if i == j {
                    key.require(
                        &name,
                        *w == 0.0,
                        "self-connection must be 0 (use w_fe and beta)",
                    )?;
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tekken_table_entries_land_in_the_papers_indices() {
        let w = Weights::tekken_walking();
        // Papers index 1..4 = LF, LH, RF, RH; w_{13} is into LF from RF.
        assert_eq!(w.from_leg(Leg::LF, Leg::RF), -2.0);
        assert_eq!(w.from_leg(Leg::RH, Leg::LH), -2.0);
        assert_eq!(w.from_leg(Leg::LH, Leg::LF), -0.57); // w_21
        assert_eq!(w.from_leg(Leg::RH, Leg::RF), -0.57); // w_43
        assert_eq!(w.from_leg(Leg::LF, Leg::LH), 0.0); // w_12
        assert_eq!(w.from_leg(Leg::LF, Leg::RH), 0.0);
        for i in 0..4 {
            assert_eq!(w.0[i][i], 0.0);
        }
    }
}
