//! The per-basis attribute networks: the 14 RBF networks that predict the perceptual attributes
//! ([`crate::attributes`]) from 5-D coordinates.
//!
//! Coordinates everywhere in this module (and in [`crate::rbf`], [`crate::frontier`], [`crate::hull`],
//! [`crate::navigation`]) are **pcL/100**: the 5 L* values of a material's PC coefficients divided by
//! 100, the input scale of Serrano's networks.

use crate::attributes::{ATTRIBUTE_COUNT, Attribute};
use crate::rbf::{RbfError, RbfNetwork};
use serde::{Deserialize, Serialize};

/// The 14 attribute networks of one basis: `nets[a.index()]` predicts attribute `a` from pcL/100.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct AttributeNetworks {
    /// One single-output network per attribute, [`Attribute::ALL`] order.
    pub nets: [RbfNetwork; ATTRIBUTE_COUNT],
    /// Whether all 14 share centres and widths (ours do: k-means depends only on the inputs), so
    /// [`AttributeNetworks::predict`] computes the activations once. Computed on first use.
    #[serde(skip)]
    shared: std::sync::OnceLock<bool>,
}

impl PartialEq for AttributeNetworks {
    fn eq(&self, other: &Self) -> bool {
        self.nets == other.nets
    }
}

impl AttributeNetworks {
    /// Wraps 14 networks, checking that each is 5-D → 1.
    pub fn new(nets: [RbfNetwork; ATTRIBUTE_COUNT]) -> Result<Self, RbfError> {
        for n in &nets {
            if n.input_dim() != 5 || n.output_dim() != 1 {
                return Err(RbfError::Shape(format!(
                    "attribute networks must be 5 → 1, got {} → {}",
                    n.input_dim(),
                    n.output_dim()
                )));
            }
        }
        Ok(AttributeNetworks {
            nets,
            shared: std::sync::OnceLock::new(),
        })
    }

    /// Serrano's released networks (see [`crate::serrano::load_rbf_models`]).
    pub fn serrano(
        path: &std::path::Path,
    ) -> Result<Self, softpca_basis::serrano_data::SerranoError> {
        let nets = crate::serrano::load_rbf_models(path)?;
        AttributeNetworks::new(nets).map_err(|e| {
            softpca_basis::serrano_data::SerranoError::Invalid {
                path: path.to_path_buf(),
                message: e.to_string(),
            }
        })
    }

    /// The network of one attribute.
    pub fn net(&self, a: Attribute) -> &RbfNetwork {
        &self.nets[a.index()]
    }

    /// One attribute at `x` (pcL/100). Not clamped: a network may leave \[0,1\] outside its data.
    pub fn predict_one(&self, a: Attribute, x: &[f64; 5]) -> f64 {
        self.nets[a.index()].predict_scalar(x)
    }

    /// All 14 attributes at `x` (pcL/100), [`Attribute::ALL`] order. Not clamped.
    pub fn predict(&self, x: &[f64; 5]) -> [f64; ATTRIBUTE_COUNT] {
        let mut out = [0.0; ATTRIBUTE_COUNT];
        let shared = *self
            .shared
            .get_or_init(|| self.nets.iter().all(|n| n.same_centres(&self.nets[0])));
        if shared {
            let n = self.nets[0].n_centres();
            let mut buf = [0.0f64; 128];
            let mut heap;
            let psi: &mut [f64] = if n <= buf.len() {
                &mut buf[..n]
            } else {
                heap = vec![0.0; n];
                &mut heap
            };
            self.nets[0].activations(x, psi);
            for (o, net) in out.iter_mut().zip(&self.nets) {
                let th = net.theta(0);
                *o = th[0]
                    + th[1..]
                        .iter()
                        .zip(psi.iter())
                        .map(|(t, p)| t * p)
                        .sum::<f64>();
            }
        } else {
            for (o, n) in out.iter_mut().zip(&self.nets) {
                *o = n.predict_scalar(x);
            }
        }
        out
    }

    /// Gradient of one attribute with respect to `x` (for the editor's optimiser).
    pub fn gradient(&self, a: Attribute, x: &[f64; 5]) -> [f64; 5] {
        let mut g = [0.0; 5];
        self.nets[a.index()].gradient_scalar(x, &mut g);
        g
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shared_centre_fast_path_equals_per_network_evaluation() {
        use crate::rbf::{Fit, ParamGuard, RbfParams};
        let x =
            ndarray::Array2::from_shape_fn((80, 5), |(i, k)| ((i * 7 + k * 3) % 11) as f64 / 11.0);
        let y = ndarray::Array2::from_shape_fn((80, ATTRIBUTE_COUNT), |(i, a)| {
            ((i + a) % 5) as f64 / 5.0
        });
        let net = RbfParams::new(12, 0.5)
            .check()
            .unwrap()
            .fit(&linfa::DatasetBase::new(x, y))
            .unwrap();
        let nets = AttributeNetworks::new(net.split_outputs().try_into().unwrap()).unwrap();
        let p = [0.3, 0.1, 0.7, 0.2, 0.5];
        let fast = nets.predict(&p);
        for a in Attribute::ALL {
            assert_eq!(fast[a.index()], nets.predict_one(a, &p), "{a}");
        }
        let json = serde_json::to_string(&nets).unwrap();
        let back: AttributeNetworks = serde_json::from_str(&json).unwrap();
        assert_eq!(back, nets);
        assert_eq!(back.predict(&p), fast);
    }
}
