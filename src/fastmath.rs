//! Small exact replacements for standard functions on the fitness hot
//! path.
//!
//! `at_least`/`at_most` are `f64::max`/`f64::min` with the bound known not
//! to be NaN: the standard ones must also return the other argument when
//! either is NaN, which takes five instructions on x86-64 instead of one.
//!
//! acos without the C library call: libm's acos is the single largest cost
//! in a fitness evaluation (one per interior path sample), and glibc's
//! version takes slow, extra-precise paths. This is fdlibm's e_acos.c (Sun
//! Microsystems, 1993; the algorithm FreeBSD's and musl's libm use) but for
//! one correction term (see [`acos_upper`]), and is accurate to within 1
//! ulp: results differ from glibc's in the last bit at most, far below
//! anything the fitness can resolve.

// The constants are fdlibm's, digit for digit.
#![allow(clippy::excessive_precision)]

use std::f64::consts::PI;

/// `x.max(lo)` for a bound `lo` that is not NaN (a NaN `x` gives `lo`, as
/// `f64::max` does); compiles to a single `maxsd`.
#[inline(always)]
pub fn at_least(x: f64, lo: f64) -> f64 {
    if x > lo {
        x
    } else {
        lo
    }
}

/// `x.min(hi)` for a bound `hi` that is not NaN (a NaN `x` gives `hi`, as
/// `f64::min` does); compiles to a single `minsd`.
#[inline(always)]
pub fn at_most(x: f64, hi: f64) -> f64 {
    if x < hi {
        x
    } else {
        hi
    }
}

const PIO2_HI: f64 = std::f64::consts::FRAC_PI_2;
const PIO2_LO: f64 = 6.123_233_995_736_766_036e-17;
const PS0: f64 = 1.666_666_666_666_666_574e-01;
const PS1: f64 = -3.255_658_186_224_009_154e-01;
const PS2: f64 = 2.012_125_321_348_629_259e-01;
const PS3: f64 = -4.005_553_450_067_941_140e-02;
const PS4: f64 = 7.915_349_942_898_145_322e-04;
const PS5: f64 = 3.479_331_075_960_211_676e-05;
const QS1: f64 = -2.403_394_911_734_414_219e+00;
const QS2: f64 = 2.020_945_760_233_505_695e+00;
const QS3: f64 = -6.882_839_716_054_532_930e-01;
const QS4: f64 = 7.703_815_055_590_193_528e-02;

/// The rational approximation R(z) of asin(sqrt z)/sqrt z - 1 ... as fdlibm.
#[inline(always)]
fn ratio(z: f64) -> f64 {
    let p = z * (PS0 + z * (PS1 + z * (PS2 + z * (PS3 + z * (PS4 + z * PS5)))));
    let q = 1.0 + z * (QS1 + z * (QS2 + z * (QS3 + z * QS4)));
    p / q
}

/// arccos(x) in radians, x in [-1, 1]; NaN outside (as `f64::acos`).
#[inline]
pub fn acos(x: f64) -> f64 {
    let ax = x.abs();
    if ax >= 1.0 {
        return if x == 1.0 {
            0.0
        } else if x == -1.0 {
            PI
        } else {
            f64::NAN
        };
    }
    if ax < 0.5 {
        if ax <= f64::EPSILON * 2f64.powi(-5) {
            return PIO2_HI + PIO2_LO;
        }
        let r = ratio(x * x);
        return PIO2_HI - (x - (PIO2_LO - x * r));
    }
    if x < 0.0 {
        let z = (1.0 + x) * 0.5;
        let s = z.sqrt();
        let w = ratio(z) * s - PIO2_LO;
        return PI - 2.0 * (s + w);
    }
    acos_upper(x)
}

/// arccos(x) for x in [0.5, 1), exactly as [`acos`] computes it there:
/// 2 asin(sqrt z) with z = (1 - x) / 2. Straight-line code (no branches),
/// so a loop over many values vectorises; path turns of less than 60
/// degrees all land here.
///
/// fdlibm adds a correction for the rounding of sqrt z here, which costs a
/// division; without it the result is still within 1 ulp of glibc's acos
/// (the tests sweep the range), and the fitness is bound by its divisions.
#[inline(always)]
pub fn acos_upper(x: f64) -> f64 {
    let z = (1.0 - x) * 0.5;
    let s = z.sqrt();
    2.0 * (s + ratio(z) * s)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ulps(a: f64, b: f64) -> u64 {
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    #[test]
    fn within_one_ulp_of_libm_over_the_whole_domain() {
        let mut worst = 0;
        let n = 2_000_000;
        for i in 0..=n {
            let x = -1.0 + 2.0 * i as f64 / n as f64;
            worst = worst.max(ulps(acos(x), x.acos()));
        }
        // Near 1, where path turns live: cos of angles from 1e-8 to 0.5 rad.
        let mut t = 1e-8;
        while t < 0.5 {
            let x = f64::cos(t);
            worst = worst.max(ulps(acos(x), x.acos()));
            t *= 1.001;
        }
        assert!(worst <= 1, "worst error {worst} ulp");
    }

    #[test]
    fn the_upper_branch_is_acos_there() {
        let n = 100_000;
        for i in 0..n {
            let x = 0.5 + 0.5 * i as f64 / n as f64;
            assert_eq!(acos_upper(x).to_bits(), acos(x).to_bits(), "{x}");
        }
    }

    #[test]
    fn edges() {
        assert_eq!(acos(1.0), 0.0);
        assert_eq!(acos(-1.0), PI);
        assert!(acos(1.5).is_nan() && acos(f64::NAN).is_nan());
        assert!((acos(0.0) - std::f64::consts::FRAC_PI_2).abs() < 1e-16);
    }
}
