//! Fast hyperbolic tangent for the hidden layers.

/// Bound on the absolute error of [`fast_tanh`] against `f32::tanh` for every f32 input.
///
/// An exhaustive sweep over all f32 in `[0, 12]` found 3.58e-7 (at x = 4.912), about
/// 6 ulp of values near 1; the function is exactly odd and saturates beyond 9, which
/// covers all other inputs. The fitted rational itself is within 3.1e-8: the rest is f32
/// rounding in its evaluation. The tests re-check the bound on a dense grid.
pub const FAST_TANH_MAX_ABS_ERROR: f32 = 3.6e-7;

/// Beyond this the rational fit is not used: `1 - tanh(9)` is 3.0e-8, below half an
/// f32 ulp of 1.0, so saturating here costs no accuracy.
const SATURATION: f32 = 9.0;

// Odd/even minimax-style fit tanh(x) ~ x P(x^2) / Q(x^2) on [0, 9], obtained by Lawson
// reweighted linear least squares; P has degree 4 and Q degree 4 in x^2.
const P0: f32 = 9.999999e-1;
const P1: f32 = 1.337_318_1e-1;
const P2: f32 = 3.486_560_4e-3;
const P3: f32 = 2.047_144_2e-5;
const P4: f32 = 1.318_363_55e-8;
const Q1: f32 = 4.670_647_7e-1;
const Q2: f32 = 2.584_190_1e-2;
const Q3: f32 = 3.271_348_5e-4;
const Q4: f32 = 7.702_432e-7;

/// Rational approximation of `tanh`, branch-free so that loops over it vectorize.
///
/// Max absolute error vs `f32::tanh` is [`FAST_TANH_MAX_ABS_ERROR`]; the result always lies
/// in `[-1, 1]`, so `1 - y^2` is a valid derivative. NaN propagates.
#[inline(always)]
pub fn fast_tanh(x: f32) -> f32 {
    let x = x.clamp(-SATURATION, SATURATION);
    let x2 = x * x;
    let numerator = x * (P0 + x2 * (P1 + x2 * (P2 + x2 * (P3 + x2 * P4))));
    let denominator = 1.0 + x2 * (Q1 + x2 * (Q2 + x2 * (Q3 + x2 * Q4)));
    (numerator / denominator).clamp(-1.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn error_bound_holds_on_dense_grid() {
        let steps = 2_000_000;
        let mut worst = 0.0f32;
        let mut worst_at = 0.0f32;
        for i in 0..=steps {
            let x = -10.0 + 20.0 * i as f32 / steps as f32;
            let err = (fast_tanh(x) - x.tanh()).abs();
            if err > worst {
                worst = err;
                worst_at = x;
            }
        }
        assert!(
            worst <= FAST_TANH_MAX_ABS_ERROR,
            "max error {worst:e} at x = {worst_at}"
        );
    }

    #[test]
    fn saturates_and_stays_in_range() {
        for x in [9.5f32, 20.0, 1e6, f32::MAX, f32::INFINITY] {
            assert_eq!(fast_tanh(x), 1.0);
            assert_eq!(fast_tanh(-x), -1.0);
        }
        assert_eq!(fast_tanh(0.0), 0.0);
        assert!(fast_tanh(f32::NAN).is_nan());
    }

    #[test]
    fn is_exactly_odd() {
        for i in 0..=200_000 {
            let x = 10.0 * i as f32 / 200_000.0;
            assert_eq!(fast_tanh(-x), -fast_tanh(x), "at {x}");
        }
    }
}
