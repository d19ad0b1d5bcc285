//! Random sampling of dataset parameters: distributions as written in recipes, and the
//! per-run random streams that make a dataset independent of thread count and shard layout.
//!
//! Every run `r` draws from its own ChaCha8 stream: key = the master seed (expanded by
//! `seed_from_u64`), stream number = `r`. Gearbox units and split shuffles use streams in
//! disjoint ranges ([`UNIT_STREAM_BASE`], [`SPLIT_STREAM_BASE`]), so no two consumers ever share
//! random numbers and adding a run never changes the draws of another.

use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Deserializer, Serialize};

use crate::error::{Error, Result};

/// First stream number used for gearbox units (unit `u` uses `UNIT_STREAM_BASE + u`).
pub const UNIT_STREAM_BASE: u64 = 1 << 62;
/// First stream number used for split shuffles.
pub const SPLIT_STREAM_BASE: u64 = 1 << 61;
/// First stream number used for the severity-by-design redraws (run `r` uses
/// `SEVERITY_STREAM_BASE + r`).
pub const SEVERITY_STREAM_BASE: u64 = 1 << 63;
/// First stream number used for the exact-balance plan (`faults.balance = "exact"`): unit `u`
/// shuffles its classes with `BALANCE_STREAM_BASE + u`, and class `c` stratifies its speeds
/// with `BALANCE_STREAM_BASE + (1 << 32) + c`.
pub const BALANCE_STREAM_BASE: u64 = 3 << 62;

/// The ChaCha8 stream `stream` under the master seed `seed`.
pub fn stream_rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng.set_word_pos(0);
    rng
}

/// The random stream of run `run`.
pub fn run_rng(seed: u64, run: u64) -> ChaCha8Rng {
    assert!(
        run < SPLIT_STREAM_BASE,
        "run index out of the run stream range"
    );
    stream_rng(seed, run)
}

/// A distribution of one scalar parameter, as written in a recipe.
///
/// In TOML either a bare number (= `fixed`) or a table with `type`:
/// `{ type = "fixed", value = 1 }`, `{ type = "uniform", min = 0, max = 1 }`,
/// `{ type = "normal", mean = 0, sd = 1, min = -3, max = 3 }` (truncated to [min, max] by
/// rejection; min and max are required so that every draw is bounded),
/// `{ type = "log_uniform", min = 0.1, max = 10 }` (min > 0), or
/// `{ type = "choice", values = [1, 2, 3], weights = [1, 1, 2] }` (weights optional, default equal).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum Dist {
    /// Always `value`.
    Fixed {
        /// The value.
        value: f64,
    },
    /// Uniform on [min, max].
    Uniform {
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
    },
    /// Normal(mean, sd) truncated to [min, max].
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation (≥ 0).
        sd: f64,
        /// Lower truncation bound.
        min: f64,
        /// Upper truncation bound.
        max: f64,
    },
    /// exp(Uniform(ln min, ln max)).
    LogUniform {
        /// Lower bound (> 0).
        min: f64,
        /// Upper bound.
        max: f64,
    },
    /// One of `values` with probabilities proportional to `weights`.
    Choice {
        /// Candidate values.
        values: Vec<f64>,
        /// Relative weights (same length as values), equal when absent.
        weights: Option<Vec<f64>>,
    },
}

#[derive(Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
enum DistTable {
    Fixed {
        value: f64,
    },
    Uniform {
        min: f64,
        max: f64,
    },
    Normal {
        mean: f64,
        sd: f64,
        min: f64,
        max: f64,
    },
    LogUniform {
        min: f64,
        max: f64,
    },
    Choice {
        values: Vec<f64>,
        #[serde(default)]
        weights: Option<Vec<f64>>,
    },
}

impl<'de> Deserialize<'de> for Dist {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        use serde::de::Error as _;
        let v = toml::Value::deserialize(d)?;
        if let Some(x) = v.as_float().or_else(|| v.as_integer().map(|i| i as f64)) {
            return Ok(Dist::Fixed { value: x });
        }
        if !v.is_table() {
            return Err(D::Error::custom(
                "a distribution is a number or a table with type = fixed | uniform | normal | log_uniform | choice",
            ));
        }
        let t: DistTable = v
            .try_into()
            .map_err(|e: toml::de::Error| D::Error::custom(e.message().replace('\n', " ")))?;
        Ok(match t {
            DistTable::Fixed { value } => Dist::Fixed { value },
            DistTable::Uniform { min, max } => Dist::Uniform { min, max },
            DistTable::Normal { mean, sd, min, max } => Dist::Normal { mean, sd, min, max },
            DistTable::LogUniform { min, max } => Dist::LogUniform { min, max },
            DistTable::Choice { values, weights } => Dist::Choice { values, weights },
        })
    }
}

impl Dist {
    /// A fixed value.
    pub const fn fixed(value: f64) -> Self {
        Dist::Fixed { value }
    }

    /// The smallest and largest value a draw can take.
    pub fn support(&self) -> (f64, f64) {
        match self {
            Dist::Fixed { value } => (*value, *value),
            Dist::Uniform { min, max }
            | Dist::Normal { min, max, .. }
            | Dist::LogUniform { min, max } => (*min, *max),
            Dist::Choice { values, .. } => values
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                    (a.min(x), b.max(x))
                }),
        }
    }

    /// Check the parameters and that every possible draw lies in `[lo, hi]` (`unit` for the
    /// message). `field` is the dotted recipe path.
    pub fn validate(&self, field: &str, lo: f64, hi: f64, unit: &str) -> Result<()> {
        let bad = |p: String| Err(Error::input(field, p));
        let finite = |x: f64| x.is_finite();
        match self {
            Dist::Fixed { value } if !finite(*value) => return bad("value must be finite".into()),
            Dist::Uniform { min, max }
            | Dist::LogUniform { min, max }
            | Dist::Normal { min, max, .. }
                if !(finite(*min) && finite(*max) && min <= max) =>
            {
                return bad(format!(
                    "needs finite min <= max, got min = {min}, max = {max}"
                ))
            }
            Dist::Normal { mean, sd, min, max } => {
                if !(finite(*mean) && finite(*sd) && *sd >= 0.0) {
                    return bad(format!(
                        "normal needs finite mean and sd >= 0, got mean = {mean}, sd = {sd}"
                    ));
                }
                // Truncation must keep a reasonable mass, else rejection sampling would stall.
                if *sd == 0.0 && (mean < min || mean > max)
                    || *sd > 0.0 && ((mean - max) / sd > 4.0 || (min - mean) / sd > 4.0)
                {
                    return bad(format!(
                        "normal(mean = {mean}, sd = {sd}) has almost no mass in [min, max] = [{min}, {max}]"
                    ));
                }
            }
            Dist::LogUniform { min, .. } if *min <= 0.0 => {
                return bad(format!("log_uniform needs min > 0, got {min}"))
            }
            Dist::Choice { values, weights } => {
                if values.is_empty() || values.iter().any(|x| !x.is_finite()) {
                    return bad("choice needs a non-empty list of finite values".into());
                }
                if let Some(w) = weights {
                    if w.len() != values.len() {
                        return bad(format!(
                            "choice weights must have one entry per value ({}), got {}",
                            values.len(),
                            w.len()
                        ));
                    }
                    if w.iter().any(|x| !(x.is_finite() && *x >= 0.0))
                        || w.iter().sum::<f64>() <= 0.0
                    {
                        return bad("choice weights must be >= 0 with a positive sum".into());
                    }
                }
            }
            _ => {}
        }
        let (a, b) = self.support();
        if a < lo || b > hi {
            let unit = if unit.is_empty() {
                String::new()
            } else {
                format!(" {unit}")
            };
            return bad(format!(
                "every value must be in [{lo}, {hi}]{unit}, but the distribution reaches [{a}, {b}]"
            ));
        }
        Ok(())
    }

    /// The value at probability `u` ∈ [0, 1] of the distribution's inverse CDF, F⁻¹(u), for
    /// stratified sampling: `fixed` → value; `uniform` → min + u (max − min); `log_uniform` →
    /// exp(ln min + u (ln max − ln min)); `choice` → the first value whose cumulative weight
    /// share exceeds u. `None` for `normal` (its truncated inverse CDF is not implemented;
    /// callers draw it with [`Dist::sample`] instead).
    pub fn quantile(&self, u: f64) -> Option<f64> {
        let u = u.clamp(0.0, 1.0);
        match self {
            Dist::Fixed { value } => Some(*value),
            Dist::Uniform { min, max } => Some(min + u * (max - min)),
            Dist::LogUniform { min, max } => Some((min.ln() + u * (max.ln() - min.ln())).exp()),
            Dist::Normal { .. } => None,
            Dist::Choice { values, weights } => {
                let w = weights.clone().unwrap_or(vec![1.0; values.len()]);
                let total: f64 = w.iter().sum();
                let mut acc = 0.0;
                for (v, wi) in values.iter().zip(&w) {
                    acc += wi / total;
                    if u < acc {
                        return Some(*v);
                    }
                }
                let last = w.iter().rposition(|&x| x > 0.0).unwrap_or(0);
                Some(values[last])
            }
        }
    }

    /// Draw one value.
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        match self {
            Dist::Fixed { value } => *value,
            Dist::Uniform { min, max } => {
                if min == max {
                    *min
                } else {
                    rng.gen_range(*min..=*max)
                }
            }
            Dist::Normal { mean, sd, min, max } => {
                if *sd == 0.0 {
                    return mean.clamp(*min, *max);
                }
                let n = rand_distr::Normal::new(*mean, *sd).expect("validated sd");
                // Rejection; validation guarantees a non-negligible acceptance rate.
                for _ in 0..100_000 {
                    let x = rand_distr::Distribution::sample(&n, rng);
                    if x >= *min && x <= *max {
                        return x;
                    }
                }
                mean.clamp(*min, *max)
            }
            Dist::LogUniform { min, max } => {
                if min == max {
                    *min
                } else {
                    rng.gen_range(min.ln()..=max.ln()).exp()
                }
            }
            Dist::Choice { values, weights } => {
                values[choose_weighted(rng, weights.as_deref().unwrap_or(&vec![1.0; values.len()]))]
            }
        }
    }
}

/// Index drawn with probability proportional to `weights` (weights ≥ 0, positive sum).
pub fn choose_weighted<R: Rng + ?Sized>(rng: &mut R, weights: &[f64]) -> usize {
    let total: f64 = weights.iter().sum();
    let mut x = rng.gen_range(0.0..total);
    for (i, &w) in weights.iter().enumerate() {
        if x < w {
            return i;
        }
        x -= w;
    }
    // Rounding at the top end: the last index with positive weight.
    weights.iter().rposition(|&w| w > 0.0).unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> std::result::Result<Dist, String> {
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct W {
            d: Dist,
        }
        toml::from_str::<W>(&format!("d = {s}"))
            .map(|w| w.d)
            .map_err(|e| e.message().to_string())
    }

    #[test]
    fn quantile_inverts_the_cdf() {
        let u = Dist::Uniform {
            min: 600.0,
            max: 1800.0,
        };
        assert_eq!(u.quantile(0.25), Some(900.0));
        let l = Dist::LogUniform {
            min: 1.0,
            max: 100.0,
        };
        assert!((l.quantile(0.5).unwrap() - 10.0).abs() < 1e-12);
        let c = Dist::Choice {
            values: vec![1.0, 2.0, 3.0],
            weights: Some(vec![1.0, 0.0, 3.0]),
        };
        assert_eq!(c.quantile(0.2), Some(1.0));
        assert_eq!(c.quantile(0.3), Some(3.0));
        assert_eq!(c.quantile(1.0), Some(3.0));
        assert_eq!(Dist::fixed(5.0).quantile(0.9), Some(5.0));
        let n = Dist::Normal {
            mean: 0.0,
            sd: 1.0,
            min: -1.0,
            max: 1.0,
        };
        assert_eq!(n.quantile(0.5), None);
    }

    #[test]
    fn parses_every_form() {
        assert_eq!(parse("3").unwrap(), Dist::fixed(3.0));
        assert_eq!(parse("2.5").unwrap(), Dist::fixed(2.5));
        assert_eq!(
            parse("{ type = \"uniform\", min = 1, max = 2 }").unwrap(),
            Dist::Uniform { min: 1.0, max: 2.0 }
        );
        assert!(matches!(
            parse("{ type = \"normal\", mean = 1, sd = 0.1, min = 0.5, max = 1.5 }").unwrap(),
            Dist::Normal { .. }
        ));
        assert!(matches!(
            parse("{ type = \"log_uniform\", min = 0.1, max = 2 }").unwrap(),
            Dist::LogUniform { .. }
        ));
        assert!(matches!(
            parse("{ type = \"choice\", values = [1, 2], weights = [1, 3] }").unwrap(),
            Dist::Choice { .. }
        ));
    }

    #[test]
    fn refuses_unknown_type_and_keys() {
        assert!(parse("{ type = \"gamma\", k = 1 }").is_err());
        let e = parse("{ type = \"uniform\", min = 1, max = 2, mean = 3 }").unwrap_err();
        assert!(e.contains("mean"), "{e}");
        assert!(parse("\"five\"").is_err());
    }

    #[test]
    fn validation_names_field_and_range() {
        let d = Dist::Uniform { min: 0.5, max: 1.5 };
        let e = d
            .validate("faults.wc_ratio", 0.0, 1.0, "")
            .unwrap_err()
            .to_string();
        assert!(e.contains("faults.wc_ratio") && e.contains("[0, 1]"), "{e}");
        assert!(Dist::LogUniform { min: 0.0, max: 1.0 }
            .validate("x", 0.0, 9.0, "")
            .is_err());
        assert!(Dist::Uniform { min: 2.0, max: 1.0 }
            .validate("x", 0.0, 9.0, "")
            .is_err());
        assert!(Dist::Normal {
            mean: 0.0,
            sd: 1.0,
            min: 10.0,
            max: 11.0
        }
        .validate("x", 0.0, 99.0, "")
        .is_err());
        assert!(Dist::Choice {
            values: vec![1.0],
            weights: Some(vec![1.0, 2.0])
        }
        .validate("x", 0.0, 9.0, "")
        .is_err());
        assert!(d.validate("x", 0.0, 2.0, "").is_ok());
    }

    #[test]
    fn draws_stay_in_support_and_match_moments() {
        let mut rng = stream_rng(7, 0);
        let dists = [
            Dist::Uniform { min: 1.0, max: 3.0 },
            Dist::Normal {
                mean: 2.0,
                sd: 0.5,
                min: 1.0,
                max: 3.0,
            },
            Dist::LogUniform { min: 1.0, max: 3.0 },
            Dist::Choice {
                values: vec![1.0, 3.0],
                weights: Some(vec![1.0, 1.0]),
            },
        ];
        for d in &dists {
            let n = 20_000;
            let mut mean = 0.0;
            for _ in 0..n {
                let x = d.sample(&mut rng);
                assert!((1.0..=3.0).contains(&x), "{d:?} drew {x}");
                mean += x / n as f64;
            }
            // All but log-uniform are symmetric about 2; log-uniform mean = 2/ln 3.
            let expect = if matches!(d, Dist::LogUniform { .. }) {
                2.0 / 3f64.ln()
            } else {
                2.0
            };
            assert!(
                (mean - expect).abs() < 0.03,
                "{d:?}: mean {mean}, expected {expect}"
            );
        }
    }

    #[test]
    fn streams_are_independent_and_reproducible() {
        let a: Vec<u64> = (0..4).map(|_| run_rng(1, 5).gen()).collect();
        let b: Vec<u64> = (0..4).map(|_| run_rng(1, 5).gen()).collect();
        assert_eq!(a, b);
        let x: u64 = run_rng(1, 5).gen();
        let y: u64 = run_rng(1, 6).gen();
        let z: u64 = run_rng(2, 5).gen();
        assert!(x != y && x != z);
    }

    #[test]
    fn weighted_choice_respects_zero_weights() {
        let mut rng = stream_rng(3, 1);
        for _ in 0..1000 {
            assert_ne!(choose_weighted(&mut rng, &[1.0, 0.0, 2.0]), 1);
        }
    }
}
