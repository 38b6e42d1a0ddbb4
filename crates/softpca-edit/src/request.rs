//! Edit requests as users type them: `NAME=VALUE` (absolute, in [0, 1]) or `NAME=+D` / `NAME=-D`
//! (relative to the current value). Names are the paper's Table 1 names, Serrano's keys or short
//! aliases (see [`Attribute::from_name`]): `glossy=0.8`, `metallic=-0.2`, `sharpness=+0.1`,
//! `"strength of reflections"=0.3`.

// Small fixed-size numeric kernels read best with explicit indices.
#![allow(clippy::needless_range_loop)]

use serde::{Deserialize, Serialize};
use softpca_perceptual::attributes::{ATTRIBUTE_COUNT, Attribute};

/// What a request asks for.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", content = "value", rename_all = "lowercase")]
pub enum Target {
    /// Set the attribute to this value (in [0, 1]).
    Absolute(f64),
    /// Change the attribute by this amount (in [−1, 1]); the result is clamped into [0, 1].
    Relative(f64),
}

/// One parsed `NAME=VALUE` request.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EditRequest {
    /// The attribute.
    pub attribute: Attribute,
    /// The target.
    pub target: Target,
}

/// Why a request could not be parsed.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum RequestError {
    /// No `=` in the request.
    #[error("request `{0}` is not NAME=VALUE (e.g. glossy=0.8, metallic=-0.2)")]
    Syntax(String),
    /// Unknown attribute name.
    #[error("unknown attribute `{name}` in `{request}` (known: {known})")]
    UnknownAttribute {
        /// The name typed.
        name: String,
        /// The whole request.
        request: String,
        /// The accepted keys.
        known: String,
    },
    /// The value is not a number.
    #[error("value `{value}` in `{request}` is not a number")]
    NotANumber {
        /// The value typed.
        value: String,
        /// The whole request.
        request: String,
    },
    /// An absolute value outside [0, 1], or a relative one outside [−1, 1].
    #[error("value {value} in `{request}` is outside {range}")]
    OutOfRange {
        /// The value.
        value: f64,
        /// The whole request.
        request: String,
        /// The allowed range.
        range: &'static str,
    },
    /// The same attribute twice.
    #[error("attribute `{0}` is requested more than once")]
    Duplicate(Attribute),
}

impl EditRequest {
    /// Parse `NAME=VALUE`, `NAME=+D` or `NAME=-D`.
    ///
    /// A leading sign makes the value relative: `metallic=-0.2` lowers metallic by 0.2 (the issue's
    /// CLI convention); `metallic=0.2` sets it to 0.2.
    pub fn parse(s: &str) -> Result<EditRequest, RequestError> {
        let Some((name, value)) = s.split_once('=') else {
            return Err(RequestError::Syntax(s.to_string()));
        };
        let name = name.trim();
        let value = value.trim();
        let attribute =
            Attribute::from_name(name).ok_or_else(|| RequestError::UnknownAttribute {
                name: name.to_string(),
                request: s.to_string(),
                known: Attribute::ALL.map(|a| a.key()).join(", "),
            })?;
        let relative = value.starts_with('+') || value.starts_with('-');
        let v: f64 = value.parse().map_err(|_| RequestError::NotANumber {
            value: value.to_string(),
            request: s.to_string(),
        })?;
        if !v.is_finite() {
            return Err(RequestError::NotANumber {
                value: value.to_string(),
                request: s.to_string(),
            });
        }
        let target = if relative {
            if !(-1.0..=1.0).contains(&v) {
                return Err(RequestError::OutOfRange {
                    value: v,
                    request: s.to_string(),
                    range: "[-1, 1] (relative change)",
                });
            }
            Target::Relative(v)
        } else {
            if !(0.0..=1.0).contains(&v) {
                return Err(RequestError::OutOfRange {
                    value: v,
                    request: s.to_string(),
                    range: "[0, 1]",
                });
            }
            Target::Absolute(v)
        };
        Ok(EditRequest { attribute, target })
    }

    /// Parse several requests, rejecting duplicates.
    pub fn parse_all<S: AsRef<str>>(items: &[S]) -> Result<Vec<EditRequest>, RequestError> {
        let mut out: Vec<EditRequest> = Vec::with_capacity(items.len());
        for s in items {
            let r = EditRequest::parse(s.as_ref())?;
            if out.iter().any(|o| o.attribute == r.attribute) {
                return Err(RequestError::Duplicate(r.attribute));
            }
            out.push(r);
        }
        Ok(out)
    }

    /// The absolute target given the current attribute values (relative targets clamped into
    /// [0, 1]).
    pub fn resolve(&self, current: &[f64; ATTRIBUTE_COUNT]) -> f64 {
        match self.target {
            Target::Absolute(v) => v,
            Target::Relative(d) => (current[self.attribute.index()] + d).clamp(0.0, 1.0),
        }
    }
}

impl std::fmt::Display for EditRequest {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.target {
            Target::Absolute(v) => write!(f, "{}={v}", self.attribute.key()),
            Target::Relative(d) => write!(f, "{}={d:+}", self.attribute.key()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn absolute_relative_and_aliases() {
        let r = EditRequest::parse("glossy=0.8").unwrap();
        assert_eq!(r.attribute, Attribute::Glossy);
        assert_eq!(r.target, Target::Absolute(0.8));
        let r = EditRequest::parse("metal=-0.2").unwrap();
        assert_eq!(r.attribute, Attribute::Metallic);
        assert_eq!(r.target, Target::Relative(-0.2));
        let r = EditRequest::parse(" Sharpness = +0.25 ").unwrap();
        assert_eq!(r.attribute, Attribute::ReflectionSharpness);
        assert_eq!(r.target, Target::Relative(0.25));
        let r = EditRequest::parse("strength of reflections=0").unwrap();
        assert_eq!(r.attribute, Attribute::ReflectionStrength);
        assert_eq!(
            EditRequest::parse("refsharp=1").unwrap().target,
            Target::Absolute(1.0)
        );
    }

    #[test]
    fn resolve_clamps_relative_targets() {
        let mut cur = [0.5; ATTRIBUTE_COUNT];
        cur[Attribute::Glossy.index()] = 0.9;
        let r = EditRequest::parse("glossy=+0.3").unwrap();
        assert_eq!(r.resolve(&cur), 1.0);
        let r = EditRequest::parse("glossy=-0.3").unwrap();
        assert!((r.resolve(&cur) - 0.6).abs() < 1e-12);
        let r = EditRequest::parse("glossy=0.1").unwrap();
        assert_eq!(r.resolve(&cur), 0.1);
    }

    #[test]
    fn bad_requests_are_typed_errors() {
        assert!(matches!(
            EditRequest::parse("glossy"),
            Err(RequestError::Syntax(_))
        ));
        assert!(matches!(
            EditRequest::parse("shiny=0.5"),
            Err(RequestError::UnknownAttribute { .. })
        ));
        assert!(matches!(
            EditRequest::parse("glossy=lots"),
            Err(RequestError::NotANumber { .. })
        ));
        assert!(matches!(
            EditRequest::parse("glossy=nan"),
            Err(RequestError::NotANumber { .. })
        ));
        assert!(matches!(
            EditRequest::parse("glossy=1.5"),
            Err(RequestError::OutOfRange { .. })
        ));
        assert!(matches!(
            EditRequest::parse("glossy=+1.5"),
            Err(RequestError::OutOfRange { .. })
        ));
        assert!(matches!(
            EditRequest::parse_all(&["glossy=0.2", "gloss=0.3"]),
            Err(RequestError::Duplicate(Attribute::Glossy))
        ));
        let msg = EditRequest::parse("shiny=0.5").unwrap_err().to_string();
        assert!(msg.contains("shiny") && msg.contains("glossy"), "{msg}");
    }

    #[test]
    fn display_round_trips() {
        for s in ["glossy=0.8", "metallic=-0.2", "refsharp=+0.1"] {
            let r = EditRequest::parse(s).unwrap();
            assert_eq!(EditRequest::parse(&r.to_string()).unwrap(), r);
        }
    }
}
