//! A reflection symmetry of the unknowns, to solve inside its invariant subspace.
//!
//! A mirror-symmetric ribbon is invariant under `x -> -x` combined with a
//! half turn about the long axis; so is the helicoid branch, at every twist.
//! Longitudinal wrinkles and transverse buckles break the symmetry. Newton
//! restricted to the symmetric subspace therefore follows the helicoid past
//! its onset as an exact equilibrium (a saddle of the full energy, a minimum
//! in the subspace), which is what the stability bracket needs; without the
//! restriction, round-off in the unstable direction grows and the iterates
//! slide off the saddle.

/// A linear involution `S` on the unknowns: `(S v)_i = sign_i * v_{partner_i}`.
#[derive(Debug, Clone, PartialEq)]
pub struct Reflection {
    partner: Vec<usize>,
    sign: Vec<f64>,
}

impl Reflection {
    /// Build from each unknown's partner and sign. Panics unless the map is an
    /// involution (`partner[partner[i]] == i` with the same sign).
    pub fn new(partner: Vec<usize>, sign: Vec<f64>) -> Reflection {
        assert_eq!(partner.len(), sign.len());
        for (i, &j) in partner.iter().enumerate() {
            assert!(
                partner[j] == i && sign[j] == sign[i],
                "not an involution at unknown {i}"
            );
        }
        Reflection { partner, sign }
    }

    /// Number of unknowns.
    pub fn len(&self) -> usize {
        self.partner.len()
    }

    /// Whether there are no unknowns.
    pub fn is_empty(&self) -> bool {
        self.partner.is_empty()
    }

    /// Replace `v` by its symmetric part `(v + S v) / 2`.
    pub fn symmetrize(&self, v: &mut [f64]) {
        for i in 0..v.len() {
            let j = self.partner[i];
            if j > i {
                let (a, b) = (v[i], self.sign[i] * v[j]);
                let m = 0.5 * (a + b);
                v[i] = m;
                v[j] = self.sign[i] * m;
            } else if j == i {
                v[i] = if self.sign[i] > 0.0 { v[i] } else { 0.0 };
            }
        }
    }

    /// Largest component of the antisymmetric part `(v - S v) / 2`.
    pub fn asymmetry(&self, v: &[f64]) -> f64 {
        (0..v.len())
            .map(|i| 0.5 * (v[i] - self.sign[i] * v[self.partner[i]]).abs())
            .fold(0.0, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn symmetric_part_is_invariant_and_idempotent() {
        // Unknowns 0 <-> 2 with sign -1, 1 fixed (+1), 3 fixed (-1: forced to zero).
        let s = Reflection::new(vec![2, 1, 0, 3], vec![-1.0, 1.0, -1.0, -1.0]);
        let mut v = vec![1.0, 5.0, 3.0, 7.0];
        s.symmetrize(&mut v);
        assert_eq!(v, vec![-1.0, 5.0, 1.0, 0.0]);
        assert_eq!(s.asymmetry(&v), 0.0);
        let w = v.clone();
        s.symmetrize(&mut v);
        assert_eq!(v, w);
        assert_eq!(s.asymmetry(&[1.0, 0.0, 1.0, 0.0]), 1.0);
    }

    #[test]
    #[should_panic(expected = "not an involution")]
    fn rejects_a_map_that_is_not_an_involution() {
        Reflection::new(vec![1, 2, 0], vec![1.0; 3]);
    }
}
