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
//!
//! Cosine and sine of angles within a turn ([`cos_turn`], [`sin_turn`]):
//! the large-prey attack of DOA and IDOA takes two per coordinate of every
//! move, and glibc's calls, each with its own range tests, were over half
//! of building a move. These are fdlibm's kernels (`k_cos.c`, `k_sin.c`)
//! after a reduction to the nearest quarter turn, without branches, so a
//! loop over a move's angles vectorises.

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

// fdlibm's e_rem_pio2.c: 2/pi (the same double), and pi/2 as 33 bits
// plus the rest.
const INV_PIO2: f64 = std::f64::consts::FRAC_2_PI;
const PIO2_1: f64 = 1.570_796_326_734_125_614_17e+00;
const PIO2_1T: f64 = 6.077_100_506_506_192_249_32e-11;
/// 1.5 * 2^52: adding it rounds a number of magnitude below 2^51 to an
/// integer, which its low mantissa bits then hold.
const TO_INT: f64 = 1.5 / f64::EPSILON;

const C1: f64 = 4.166_666_666_666_660_190_37e-02;
const C2: f64 = -1.388_888_888_887_410_957_49e-03;
const C3: f64 = 2.480_158_728_947_672_941_78e-05;
const C4: f64 = -2.755_731_435_139_066_330_35e-07;
const C5: f64 = 2.087_572_321_298_174_827_90e-09;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;
const S1: f64 = -1.666_666_666_666_663_243_48e-01;
const S2: f64 = 8.333_333_333_322_489_461_24e-03;
const S3: f64 = -1.984_126_982_985_794_931_34e-04;
const S4: f64 = 2.755_731_370_707_006_767_89e-06;
const S5: f64 = -2.505_076_025_340_686_341_95e-08;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;

/// fdlibm's __kernel_cos: cos(x + y) for |x| <= pi/4, y the tail of x.
#[inline(always)]
fn kernel_cos(x: f64, y: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    w + (((1.0 - w) - hz) + (z * r - x * y))
}

/// fdlibm's __kernel_sin: sin(x + y) for |x| <= pi/4, y the tail of x.
#[inline(always)]
fn kernel_sin(x: f64, y: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
    let v = z * x;
    x - ((z * (0.5 * y - v * r) - y) - v * S1)
}

/// cos(t + shift pi/2) for |t| <= 4 pi, without branches.
#[inline(always)]
fn cos_quarters(t: f64, shift: u64) -> f64 {
    debug_assert!(t.abs() <= 4.0 * PI, "{t} is outside the reduction's range");
    let big = t * INV_PIO2 + TO_INT;
    let n = big - TO_INT;
    // t = n pi/2 + y, y in [-pi/4, pi/4], as the head y0 and tail y1.
    let r = t - n * PIO2_1;
    let w = n * PIO2_1T;
    let y0 = r - w;
    let y1 = (r - y0) - w;
    // cos(y + q pi/2) is cos y, -sin y, -cos y, sin y for q = 0, 1, 2, 3.
    let q = big.to_bits().wrapping_add(shift);
    let (c, s) = (kernel_cos(y0, y1), kernel_sin(y0, y1));
    let v = if q & 1 == 0 { c } else { s };
    f64::from_bits(v.to_bits() ^ (((q + 1) & 2) << 62))
}

/// cos t for |t| <= 4 pi, within an ulp or so of `f64::cos`.
#[inline(always)]
pub fn cos_turn(t: f64) -> f64 {
    cos_quarters(t, 0)
}

/// sin t for |t| <= 4 pi, within an ulp or so of `f64::sin`.
#[inline(always)]
pub fn sin_turn(t: f64) -> f64 {
    // sin t = cos(t - pi/2): three quarters on.
    cos_quarters(t, 3)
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

    #[test]
    fn cosine_and_sine_match_libm_within_a_turn() {
        let (mut worst_c, mut worst_s) = (0.0f64, 0.0f64);
        let n = 2_000_000;
        for i in 0..=n {
            // As the large-prey attack calls them: 2 pi r, r in [0, 1].
            let t = 2.0 * PI * (i as f64 / n as f64);
            worst_c = worst_c.max((cos_turn(t) - t.cos()).abs());
            worst_s = worst_s.max((sin_turn(t) - t.sin()).abs());
        }
        assert!(
            worst_c <= 2.3e-16 && worst_s <= 2.3e-16,
            "{worst_c:e} {worst_s:e}"
        );
        // Negative angles and the whole range, where the quarters wrap.
        for i in -1000..=1000 {
            let t = 4.0 * PI * (i as f64 / 1000.0);
            assert!((cos_turn(t) - t.cos()).abs() <= 2.3e-16, "cos {t}");
            assert!((sin_turn(t) - t.sin()).abs() <= 2.3e-16, "sin {t}");
        }
    }

    #[test]
    fn cosine_and_sine_at_the_quarter_turns() {
        for k in 0..=8 {
            let t = k as f64 * std::f64::consts::FRAC_PI_4;
            assert!((cos_turn(t) - t.cos()).abs() <= 1.2e-16, "cos {k} pi/4");
            assert!((sin_turn(t) - t.sin()).abs() <= 1.2e-16, "sin {k} pi/4");
        }
        assert_eq!(cos_turn(0.0), 1.0);
        assert_eq!(sin_turn(0.0), 0.0);
        // Tiny angles keep their relative accuracy.
        let t = 1e-300;
        assert_eq!(sin_turn(t), t);
    }
}
