//! The backlash (dead-zone) nonlinearity f(x) of a gear pair with clearance 2b.

/// Dead zone of half-width `b` ≥ 0: f(x) = x − b (x > b), 0 (|x| ≤ b), x + b (x < −b).
/// With b = 0 this is f(x) = x, the pre-loaded zero-backlash drive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Backlash {
    /// Half-width b.
    pub b: f64,
}

/// Contact regime at a point of an orbit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Contact {
    /// Drive-side flank in contact (x > b).
    Drive,
    /// Teeth separated (|x| ≤ b).
    Separated,
    /// Back-side flank in contact (x < −b).
    Back,
}

impl Backlash {
    /// Dead zone of half-width `b`.
    pub fn new(b: f64) -> Self {
        Backlash { b }
    }
    /// Whether the nonlinearity is absent (b = 0).
    #[inline]
    pub fn is_linear(&self) -> bool {
        self.b == 0.0
    }
    /// f(x).
    #[inline]
    pub fn f(&self, x: f64) -> f64 {
        if x > self.b {
            x - self.b
        } else if x < -self.b {
            x + self.b
        } else {
            0.0
        }
    }
    /// f'(x) (1 in contact, 0 separated; at the kinks the contact side's value).
    #[inline]
    pub fn df(&self, x: f64) -> f64 {
        if self.is_linear() || x.abs() > self.b {
            1.0
        } else {
            0.0
        }
    }
    /// Contact regime at x.
    #[inline]
    pub fn contact(&self, x: f64) -> Contact {
        if x > self.b || self.is_linear() {
            Contact::Drive
        } else if x < -self.b {
            Contact::Back
        } else {
            Contact::Separated
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn dead_zone_is_continuous_and_odd() {
        let f = Backlash::new(0.7);
        for &x in &[-3.0, -0.7, -0.3, 0.0, 0.2, 0.7, 2.5] {
            assert_eq!(f.f(x), -f.f(-x));
        }
        assert_eq!(f.f(0.7), 0.0);
        assert_eq!(f.f(1.7), 1.0);
        assert_eq!(Backlash::new(0.0).f(-2.5), -2.5);
        assert_eq!(f.contact(0.0), Contact::Separated);
        assert_eq!(f.contact(-1.0), Contact::Back);
    }
}
