//! The contact law of one mesh with backlash (module docs of [`super`]): which flank is
//! closed, the force it carries, and the event functions whose sign changes are the contact
//! events.

use serde::{Deserialize, Serialize};
use strutt_model::train::statics::ContactState;

/// How the mesh damper acts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DampingLaw {
    /// The damper acts only through a closed flank (the train model's F = k f(u) + c u'
    /// while in contact, 0 while open); a flank releases when its force reaches zero.
    #[default]
    InContact,
    /// The damper c u' acts at all times, separated or not (the single-mesh model
    /// x'' + 2ζx' + k f(x) = …); a flank is closed while u > 0 (v < 0).
    Viscous,
}

/// The contact law of one mesh at one instant: stiffness k (N/m), damping c (N s/m),
/// total clearance 2b (m), under a damping law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshLaw {
    /// Stiffness k_m(t) (N/m).
    pub k: f64,
    /// Damping c_m (N s/m).
    pub c: f64,
    /// Total clearance 2b (m).
    pub clearance: f64,
    /// Damping law.
    pub law: DampingLaw,
}

impl MeshLaw {
    /// Working-flank event function (N): > 0 exactly when the working flank is closed.
    /// In contact: h_D = k u + min(0, c u') (zero where u = 0 with u' ≥ 0, or where the
    /// force k u + c u' = 0 with u > 0); viscous: h_D = k u.
    #[inline]
    pub fn h_drive(&self, u: f64, du: f64) -> f64 {
        match self.law {
            DampingLaw::InContact => self.k * u + (self.c * du).min(0.0),
            DampingLaw::Viscous => self.k * u,
        }
    }

    /// Its time derivative (N/s) given u', u''.
    #[inline]
    pub fn h_drive_rate(&self, du: f64, ddu: f64) -> f64 {
        match self.law {
            DampingLaw::InContact if self.c * du < 0.0 => self.k * du + self.c * ddu,
            _ => self.k * du,
        }
    }

    /// Back-flank event function (N): > 0 exactly when the back flank is closed.
    /// In contact: h_B = −(k v + max(0, c v')), v = u + 2b; viscous: h_B = −k v.
    #[inline]
    pub fn h_back(&self, u: f64, du: f64) -> f64 {
        let v = u + self.clearance;
        match self.law {
            DampingLaw::InContact => -(self.k * v + (self.c * du).max(0.0)),
            DampingLaw::Viscous => -self.k * v,
        }
    }

    /// Its time derivative (N/s).
    #[inline]
    pub fn h_back_rate(&self, du: f64, ddu: f64) -> f64 {
        match self.law {
            DampingLaw::InContact if self.c * du > 0.0 => -(self.k * du + self.c * ddu),
            _ => -self.k * du,
        }
    }

    /// The state the law gives at (u, u').
    pub fn state(&self, u: f64, du: f64) -> ContactState {
        if self.h_drive(u, du) > 0.0 {
            ContactState::Contact
        } else if self.h_back(u, du) > 0.0 {
            ContactState::BackFlank
        } else {
            ContactState::Open
        }
    }

    /// Signed mesh force in state `s` (N): k u + c u' on the working flank (≥ 0 where the
    /// law puts it there), k v + c v' on the back flank (≤ 0), 0 open. Under the viscous law
    /// the damper term c u' is added in every state.
    #[inline]
    pub fn force(&self, s: ContactState, u: f64, du: f64) -> f64 {
        let damper = self.c * du;
        match (s, self.law) {
            (ContactState::Contact, _) => self.k * u + damper,
            (ContactState::BackFlank, _) => self.k * (u + self.clearance) + damper,
            (ContactState::Open, DampingLaw::InContact) => 0.0,
            (ContactState::Open, DampingLaw::Viscous) => damper,
        }
    }

    /// Whether crossing into or out of a closed flank at (u, u') happens on the geometric
    /// part of the switching surface (u = 0 or v = 0), where the force can jump by c u';
    /// `false` on the force part (k u + c u' = 0), where it is continuous.
    pub fn geometric(&self, drive: bool, du: f64) -> bool {
        match self.law {
            DampingLaw::Viscous => true,
            DampingLaw::InContact if drive => self.c * du >= 0.0,
            DampingLaw::InContact => self.c * du <= 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The law on hand-checked points: k = 2, c = 1, 2b = 1.
    #[test]
    fn states_and_forces() {
        let l = MeshLaw {
            k: 2.0,
            c: 1.0,
            clearance: 1.0,
            law: DampingLaw::InContact,
        };
        // u > 0, force 2·0.5 − 0.5 = 0.5 > 0: closed.
        assert_eq!(l.state(0.5, -0.5), ContactState::Contact);
        assert_eq!(l.force(ContactState::Contact, 0.5, -0.5), 0.5);
        // u > 0 but k u + c u' = 1 − 2 < 0: released (open), no tensile force.
        assert_eq!(l.state(0.5, -2.0), ContactState::Open);
        // Inside the clearance.
        assert_eq!(l.state(-0.5, 3.0), ContactState::Open);
        // Back flank: v = −0.5, k v + c v' = −1 − 0.2 < 0.
        assert_eq!(l.state(-1.5, -0.2), ContactState::BackFlank);
        assert!(l.force(ContactState::BackFlank, -1.5, -0.2) < 0.0);
        // v < 0 but moving out fast: k v + c v' = −1 + 2 > 0: released.
        assert_eq!(l.state(-1.5, 2.0), ContactState::Open);
        // Event functions: continuous through the surfaces.
        assert_eq!(l.h_drive(0.0, 1.0), 0.0);
        assert_eq!(l.h_drive(0.5, -1.0), 0.0);
        assert!(l.geometric(true, 1.0) && !l.geometric(true, -1.0));
        let v = MeshLaw {
            law: DampingLaw::Viscous,
            ..l
        };
        assert_eq!(v.state(0.5, -2.0), ContactState::Contact);
        assert_eq!(v.force(ContactState::Open, -0.5, 3.0), 3.0);
    }
}
