//! The 14 perceptual attributes of Serrano et al. (paper Table 1): their order, keys, the paper's
//! wording, accepted aliases and parsing ([`Attribute`]), and the 14 values of one material
//! ([`AttributeValues`]). The networks that predict them are [`crate::networks`].

use serde::{Deserialize, Serialize};

/// Number of perceptual attributes.
pub const ATTRIBUTE_COUNT: usize = 14;

/// One of the 14 perceptual attributes, in the paper's Table 1 order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Attribute {
    /// plastic
    Plastic,
    /// rubber
    Rubber,
    /// metallic
    Metallic,
    /// fabric
    Fabric,
    /// ceramic
    Ceramic,
    /// soft
    Soft,
    /// hard
    Hard,
    /// matte
    Matte,
    /// glossy
    Glossy,
    /// bright
    Bright,
    /// rough
    Rough,
    /// strength of reflections (`refstrng`)
    #[serde(rename = "refstrng")]
    ReflectionStrength,
    /// sharpness of reflections (`refsharp`)
    #[serde(rename = "refsharp")]
    ReflectionSharpness,
    /// tint of reflections (`reftint`)
    #[serde(rename = "reftint")]
    ReflectionTint,
}

impl Attribute {
    /// All 14, in Table 1 order (the order of every `[f64; 14]` in this crate).
    pub const ALL: [Attribute; ATTRIBUTE_COUNT] = [
        Attribute::Plastic,
        Attribute::Rubber,
        Attribute::Metallic,
        Attribute::Fabric,
        Attribute::Ceramic,
        Attribute::Soft,
        Attribute::Hard,
        Attribute::Matte,
        Attribute::Glossy,
        Attribute::Bright,
        Attribute::Rough,
        Attribute::ReflectionStrength,
        Attribute::ReflectionSharpness,
        Attribute::ReflectionTint,
    ];

    /// Whether asking for this attribute means asking for another body colour: *bright* is the
    /// body's lightness, *metallic* a dark body under coloured reflections, *tint of reflections*
    /// the colour the body gives its highlight. An edit of any other attribute keeps the body.
    pub fn changes_body(self) -> bool {
        matches!(
            self,
            Attribute::Bright | Attribute::Metallic | Attribute::ReflectionTint
        )
    }

    /// Whether the attribute adds or sharpens the highlight (glossy, strength and sharpness of
    /// reflections). In the rated data strong, sharp reflections come with metals, so an edit
    /// that followed the data there would turn a plastic into a metal.
    pub fn shapes_highlight(self) -> bool {
        matches!(
            self,
            Attribute::Glossy | Attribute::ReflectionStrength | Attribute::ReflectionSharpness
        )
    }

    /// Position in [`Attribute::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }

    /// Serrano's key (`plastic`, …, `refstrng`, `refsharp`, `reftint`).
    pub fn key(self) -> &'static str {
        match self {
            Attribute::Plastic => "plastic",
            Attribute::Rubber => "rubber",
            Attribute::Metallic => "metallic",
            Attribute::Fabric => "fabric",
            Attribute::Ceramic => "ceramic",
            Attribute::Soft => "soft",
            Attribute::Hard => "hard",
            Attribute::Matte => "matte",
            Attribute::Glossy => "glossy",
            Attribute::Bright => "bright",
            Attribute::Rough => "rough",
            Attribute::ReflectionStrength => "refstrng",
            Attribute::ReflectionSharpness => "refsharp",
            Attribute::ReflectionTint => "reftint",
        }
    }

    /// The paper's wording (Table 1).
    pub fn label(self) -> &'static str {
        match self {
            Attribute::ReflectionStrength => "strength of reflections",
            Attribute::ReflectionSharpness => "sharpness of reflections",
            Attribute::ReflectionTint => "tint of reflections",
            other => other.key(),
        }
    }

    /// Accepted spellings besides [`Attribute::key`] (compared case-insensitively, with `-`, `_`
    /// and spaces ignored).
    pub fn aliases(self) -> &'static [&'static str] {
        match self {
            Attribute::Plastic => &["plasticity"],
            Attribute::Rubber => &["rubbery", "rubberlike"],
            Attribute::Metallic => &["metal", "metalness"],
            Attribute::Fabric => &["cloth", "fabriclike"],
            Attribute::Ceramic => &["porcelain"],
            Attribute::Soft => &["softness"],
            Attribute::Hard => &["hardness"],
            Attribute::Matte => &["mat", "matt", "matteness"],
            Attribute::Glossy => &["gloss", "glossiness"],
            Attribute::Bright => &["brightness", "light"],
            Attribute::Rough => &["roughness"],
            Attribute::ReflectionStrength => &[
                "strengthofreflections",
                "reflectionstrength",
                "strength",
                "refstrength",
            ],
            Attribute::ReflectionSharpness => &[
                "sharpnessofreflections",
                "reflectionsharpness",
                "sharpness",
                "sharp",
                "refsharpness",
            ],
            Attribute::ReflectionTint => &["tintofreflections", "reflectiontint", "tint"],
        }
    }

    /// Parses a key, the paper's label or an alias (case-insensitive; `-`, `_` and spaces ignored).
    pub fn from_name(name: &str) -> Option<Attribute> {
        let key: String = name
            .chars()
            .filter(|c| !matches!(c, '-' | '_' | ' '))
            .flat_map(char::to_lowercase)
            .collect();
        Attribute::ALL.into_iter().find(|a| {
            a.key() == key
                || a.label().replace(' ', "") == key
                || a.aliases().iter().any(|al| *al == key)
        })
    }
}

impl std::fmt::Display for Attribute {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.key())
    }
}

/// A name that is no attribute's key, label or alias ([`Attribute`]'s `FromStr`).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown attribute `{name}` (known: {})", known_keys())]
pub struct ParseAttributeError {
    /// The name as given.
    pub name: String,
}

/// The 14 keys, comma-separated.
fn known_keys() -> String {
    let keys: Vec<&str> = Attribute::ALL.iter().map(|a| a.key()).collect();
    keys.join(", ")
}

impl std::str::FromStr for Attribute {
    type Err = ParseAttributeError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Attribute::from_name(s).ok_or_else(|| ParseAttributeError {
            name: s.to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_aliases_round_trip() {
        for (i, a) in Attribute::ALL.iter().enumerate() {
            assert_eq!(a.index(), i);
            assert_eq!(Attribute::from_name(a.key()), Some(*a));
            assert_eq!(Attribute::from_name(a.label()), Some(*a));
            assert_eq!(Attribute::from_name(&a.key().to_uppercase()), Some(*a));
            for al in a.aliases() {
                assert_eq!(Attribute::from_name(al), Some(*a), "{al}");
            }
            let json = serde_json::to_string(a).unwrap();
            assert_eq!(json, format!("\"{}\"", a.key()));
        }
        assert_eq!(
            Attribute::from_name("Strength of reflections"),
            Some(Attribute::ReflectionStrength)
        );
        assert_eq!(
            Attribute::from_name("tint"),
            Some(Attribute::ReflectionTint)
        );
        assert!(Attribute::from_name("shiny").is_none());
        let e = "wobbly".parse::<Attribute>().unwrap_err();
        assert_eq!(e.name, "wobbly");
        assert_eq!(
            e.to_string(),
            "unknown attribute `wobbly` (known: plastic, rubber, metallic, fabric, ceramic, soft, \
             hard, matte, glossy, bright, rough, refstrng, refsharp, reftint)"
        );
    }
}

/// The 14 attribute values of one material in [`Attribute::ALL`] order (each in [0, 1] for the
/// displayed values), indexed by [`Attribute`]: `values[Attribute::Glossy]`. Serialised as the bare
/// array, so files written when this was `[f64; 14]` read unchanged.
///
/// ```
/// use softpca_perceptual::attributes::Attribute;
/// use softpca_perceptual::attributes::AttributeValues;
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
mod value_tests {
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
