//! The 14 perceptual attributes of Serrano et al. (paper Table 1): their order, keys, the paper's
//! wording, accepted aliases and parsing. Re-exported by [`crate::attributes`], the home of the
//! networks that predict them.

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
