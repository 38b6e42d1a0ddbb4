//! [`AttributeValues`]: the 14 attribute values of a material, indexed by [`Attribute`].

use crate::attributes::{ATTRIBUTE_COUNT, Attribute};
use serde::{Deserialize, Serialize};

/// The 14 attribute values of one material in [`Attribute::ALL`] order (each in [0, 1] for the
/// displayed values), indexed by [`Attribute`]: `values[Attribute::Glossy]`. Serialised as the bare
/// array, so files written when this was `[f64; 14]` read unchanged.
///
/// ```
/// use softpca_perceptual::attributes::Attribute;
/// use softpca_perceptual::values::AttributeValues;
/// let mut v = AttributeValues::default();
/// v[Attribute::Glossy] = 0.8;
/// assert_eq!(v[Attribute::Glossy], 0.8);
/// assert_eq!(v.as_array()[Attribute::Glossy.index()], 0.8);
/// let (a, x) = v.pairs().find(|(_, x)| *x > 0.0).unwrap();
/// assert_eq!(v.iter().filter(|x| **x > 0.0).count(), 1);
/// assert_eq!((a, x), (Attribute::Glossy, 0.8));
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct AttributeValues(pub [f64; ATTRIBUTE_COUNT]);

impl AttributeValues {
    /// The values as the plain array, [`Attribute::ALL`] order.
    pub fn as_array(&self) -> &[f64; ATTRIBUTE_COUNT] {
        &self.0
    }

    /// The value of one attribute.
    pub fn get(&self, attribute: Attribute) -> f64 {
        self.0[attribute.index()]
    }

    /// `(attribute, value)` in [`Attribute::ALL`] order (`iter()` gives the bare values).
    pub fn pairs(&self) -> impl Iterator<Item = (Attribute, f64)> + '_ {
        Attribute::ALL.iter().map(|&a| (a, self.0[a.index()]))
    }
}

impl From<[f64; ATTRIBUTE_COUNT]> for AttributeValues {
    fn from(values: [f64; ATTRIBUTE_COUNT]) -> Self {
        AttributeValues(values)
    }
}

impl From<AttributeValues> for [f64; ATTRIBUTE_COUNT] {
    fn from(values: AttributeValues) -> Self {
        values.0
    }
}

impl std::ops::Index<Attribute> for AttributeValues {
    type Output = f64;
    fn index(&self, attribute: Attribute) -> &f64 {
        &self.0[attribute.index()]
    }
}

impl std::ops::IndexMut<Attribute> for AttributeValues {
    fn index_mut(&mut self, attribute: Attribute) -> &mut f64 {
        &mut self.0[attribute.index()]
    }
}

impl std::ops::Index<usize> for AttributeValues {
    type Output = f64;
    fn index(&self, i: usize) -> &f64 {
        &self.0[i]
    }
}

impl std::ops::IndexMut<usize> for AttributeValues {
    fn index_mut(&mut self, i: usize) -> &mut f64 {
        &mut self.0[i]
    }
}

impl std::ops::Deref for AttributeValues {
    type Target = [f64; ATTRIBUTE_COUNT];
    fn deref(&self) -> &[f64; ATTRIBUTE_COUNT] {
        &self.0
    }
}

impl std::ops::DerefMut for AttributeValues {
    fn deref_mut(&mut self) -> &mut [f64; ATTRIBUTE_COUNT] {
        &mut self.0
    }
}

impl<'a> IntoIterator for &'a AttributeValues {
    type Item = &'a f64;
    type IntoIter = std::slice::Iter<'a, f64>;
    fn into_iter(self) -> Self::IntoIter {
        self.0.iter()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn indexing_by_attribute_and_position_agree_and_serde_is_the_bare_array() {
        let raw: [f64; ATTRIBUTE_COUNT] = std::array::from_fn(|i| i as f64 / 20.0);
        let v = AttributeValues::from(raw);
        for a in Attribute::ALL {
            assert_eq!(v[a], raw[a.index()]);
            assert_eq!(v[a.index()], raw[a.index()]);
            assert_eq!(v.get(a), raw[a.index()]);
        }
        let json = serde_json::to_string(&v).unwrap();
        assert_eq!(json, serde_json::to_string(&raw).unwrap());
        let back: AttributeValues = serde_json::from_str(&json).unwrap();
        assert_eq!(back, v);
        assert_eq!(<[f64; ATTRIBUTE_COUNT]>::from(back), raw);
    }
}
