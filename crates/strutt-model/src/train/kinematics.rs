//! Exact kinematics of a gear train: every body's speed is a rational multiple of the input
//! speed (ratios of tooth counts), so is every mesh frequency, and the train is periodic.
//!
//! Body speed ratio ρ_b = n_b / n_in; across a mesh ρ_g = ρ_p Z_p / Z_g (both bodies turn
//! in their own positive sense); a spring between two bodies joins one shaft (ρ_a = ρ_b).
//! Mesh m runs c_m = Z_p ρ_p mesh cycles per input revolution. With every c_m = a_m / b_m
//! in lowest terms, the least common period of all meshes, in input revolutions, is the
//! least common multiple of the rationals b_m / a_m:
//!
//! ```text
//! P = lcm(b_1, …, b_M) / gcd(a_1, …, a_M),   mesh m holds P c_m cycles (an integer)
//! ```

use serde::{Deserialize, Serialize};

/// A positive rational number p / q in lowest terms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Ratio {
    /// Numerator p ≥ 1.
    pub num: u64,
    /// Denominator q ≥ 1.
    pub den: u64,
}

/// Greatest common divisor (Euclid).
pub fn gcd(mut a: u128, mut b: u128) -> u128 {
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a
}

impl Ratio {
    /// One.
    pub const ONE: Ratio = Ratio { num: 1, den: 1 };

    /// p / q in lowest terms; `None` if either is zero or the reduced terms overflow u64.
    pub fn new(p: u128, q: u128) -> Option<Ratio> {
        if p == 0 || q == 0 {
            return None;
        }
        let g = gcd(p, q);
        let (p, q) = (p / g, q / g);
        Some(Ratio {
            num: u64::try_from(p).ok()?,
            den: u64::try_from(q).ok()?,
        })
    }

    /// self × a / b.
    pub fn scale(self, a: u64, b: u64) -> Option<Ratio> {
        Ratio::new(self.num as u128 * a as u128, self.den as u128 * b as u128)
    }

    /// The value as a float.
    pub fn value(self) -> f64 {
        self.num as f64 / self.den as f64
    }
}

/// The least common period of rationals c_m (cycles per input revolution): the smallest
/// P > 0 with every P c_m an integer, and those integers. `None` on overflow.
pub fn common_period(cycles_per_rev: &[Ratio]) -> Option<(Ratio, Vec<u64>)> {
    let mut l: u128 = 1; // lcm of the denominators b_m
    let mut g: u128 = 0; // gcd of the numerators a_m
    for c in cycles_per_rev {
        let b = c.den as u128;
        l = l / gcd(l, b) * b;
        if l > u64::MAX as u128 {
            return None;
        }
        g = gcd(g, c.num as u128);
    }
    let period = Ratio::new(l, g.max(1))?;
    let counts = cycles_per_rev
        .iter()
        .map(|c| {
            // P c = (l / g) (a / b): an integer by construction.
            let n = period.num as u128 * c.num as u128;
            let d = period.den as u128 * c.den as u128;
            debug_assert_eq!(n % d, 0);
            u64::try_from(n / d).ok()
        })
        .collect::<Option<Vec<u64>>>()?;
    Some((period, counts))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A worm wheel of 40 teeth on a pinion shaft of 17 teeth: per pinion revolution the
    /// worm mesh runs 40 cycles and the spur mesh 17, so the common period is one pinion
    /// revolution (gcd(40, 17) = 1), holding 40 and 17 cycles.
    #[test]
    fn worm_and_spur_on_one_shaft() {
        let (p, n) =
            common_period(&[Ratio::new(40, 1).unwrap(), Ratio::new(17, 1).unwrap()]).unwrap();
        assert_eq!(p, Ratio::ONE);
        assert_eq!(n, vec![40, 17]);
        // gcd 8: 24 and 16 teeth repeat after an eighth of a revolution (3 and 2 cycles).
        let (p, n) =
            common_period(&[Ratio::new(24, 1).unwrap(), Ratio::new(16, 1).unwrap()]).unwrap();
        assert_eq!(p, Ratio::new(1, 8).unwrap());
        assert_eq!(n, vec![3, 2]);
    }

    /// Two-stage reducer 20/50 then 15/45 (input on the 20-tooth pinion): the intermediate
    /// shaft turns at 2/5, the second mesh runs 15 · 2/5 = 6 cycles per input revolution,
    /// the first 20; common period 1/2 input revolution (10 and 3 cycles).
    #[test]
    fn two_stage_reducer() {
        let mid = Ratio::ONE.scale(20, 50).unwrap();
        assert_eq!(mid, Ratio::new(2, 5).unwrap());
        let c2 = mid.scale(15, 1).unwrap();
        let (p, n) = common_period(&[Ratio::new(20, 1).unwrap(), c2]).unwrap();
        assert_eq!(p, Ratio::new(1, 2).unwrap());
        assert_eq!(n, vec![10, 3]);
        // Every count times its cycle period is the same period.
        for (c, k) in [Ratio::new(20, 1).unwrap(), c2].iter().zip(&n) {
            assert!((*k as f64 / c.value() - p.value()).abs() < 1e-15);
        }
    }

    #[test]
    fn fractional_cycles() {
        // c = 3/2 and 5/3: P = lcm(2, 3) / gcd(3, 5) = 6: 9 and 10 cycles.
        let (p, n) =
            common_period(&[Ratio::new(3, 2).unwrap(), Ratio::new(5, 3).unwrap()]).unwrap();
        assert_eq!(p, Ratio::new(6, 1).unwrap());
        assert_eq!(n, vec![9, 10]);
    }
}
