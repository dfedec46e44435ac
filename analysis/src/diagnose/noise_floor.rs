//! The noise floor: the chi-square per residual of a model that explains the data, given
//! N and the uncertainty of the noise estimates.

use crate::metrics::{ChannelNoise, Comparison};
use serde::Serialize;

/// How far from the noise floor a fit ends.
#[derive(Clone, Debug, Serialize)]
pub struct NoiseFloor {
    pub chi2_per_residual: f64,
    /// The largest chi2/N consistent with the noise: three standard deviations above 1.
    pub limit: f64,
    pub reached: bool,
    pub n_residuals: usize,
}

/// Standard deviations of chi2/N that are still "consistent with the noise".
const SIGMAS: f64 = 3.0;

impl NoiseFloor {
    /// chi2/N of a correct model scatters by sqrt(2/N) around 1, and by more through the
    /// noise estimates: each channel's share of chi2 scales as 1/sigma^2, so a relative
    /// error e of its sigma moves chi2/N by 2 e times that share.
    pub fn new(cmp: Option<&Comparison>, noise: &[ChannelNoise], chi2: f64, n: usize) -> Self {
        let n = n.max(1) as f64;
        let mut variance = 2.0 / n;
        if let Some(cmp) = cmp {
            for c in noise {
                let share: f64 = cmp
                    .experiments
                    .iter()
                    .flat_map(|e| e.channels.iter().filter(|f| f.channel == c.channel))
                    .map(|f| f.n as f64)
                    .sum::<f64>()
                    / n;
                variance += (2.0 * share * c.relative_error).powi(2);
            }
        }
        let limit = 1.0 + SIGMAS * variance.sqrt();
        let chi2_per_residual = chi2 / n;
        NoiseFloor {
            chi2_per_residual,
            limit,
            reached: chi2_per_residual <= limit,
            n_residuals: n as usize,
        }
    }

    /// Whether a fit of this chi-square explains the data to their noise.
    pub fn explains(&self, chi2: f64) -> bool {
        chi2 / self.n_residuals.max(1) as f64 <= self.limit
    }

    /// The finding, in words.
    pub fn words(&self) -> String {
        if self.reached {
            format!(
                "the model explains these measurements to their noise (chi2/N {:.3}, \
                 consistent with the noise up to {:.3}); nothing is missing",
                self.chi2_per_residual, self.limit
            )
        } else {
            format!(
                "the model misfits beyond the noise (chi2/N {:.3}, consistent with the noise \
                 up to {:.3})",
                self.chi2_per_residual, self.limit
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noise(channel: &str, relative_error: f64) -> ChannelNoise {
        ChannelNoise {
            channel: channel.into(),
            sigma: 1.0,
            relative_error,
            pooled: Vec::new(),
        }
    }

    #[test]
    fn the_limit_is_three_sigma_of_chi2_per_residual() {
        // no comparison: only the residuals' own scatter, sqrt(2/N)
        let f = NoiseFloor::new(None, &[noise("x", 0.01)], 20_200.0, 20_000);
        assert!((f.limit - (1.0 + 3.0 * 1e-2)).abs() < 1e-12, "{f:?}");
        assert!(f.reached);
        let f = NoiseFloor::new(None, &[], 20_700.0, 20_000);
        assert!(!f.reached);
        assert!(f.words().contains("misfits beyond the noise"));
    }
}
