//! The persisted UI state (window layout choices, view settings, paths): serde, stored by eframe.
//! It holds no material data and no GPU handles: those live in the editing session and in the
//! renderer's callback resources.

use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// How original and edited are shown.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum CompareMode {
    /// Both spheres next to each other.
    SideBySide,
    /// One sphere split by a draggable wipe: original (A) left of it, edited (B) right.
    #[serde(alias = "AB")]
    Split,
}

/// Vertical scale of the lobe plot.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum PlotScale {
    /// Logarithmic when a curve would be flattened on a linear scale (peak over median > 30).
    Auto,
    /// Linear.
    Linear,
    /// Logarithmic.
    Log,
}

/// Where a material comes from.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum MaterialSource {
    /// One of the 100 MERL reference materials (tabulated from its neural BRDF).
    Reference(String),
    /// A MERL `.binary` file.
    File(PathBuf),
    /// A built-in analytic material (see [`crate::material::AnalyticMaterial`]).
    Analytic(String),
}

impl MaterialSource {
    /// A short display name.
    pub fn display_name(&self) -> String {
        match self {
            MaterialSource::Reference(n) => n.clone(),
            MaterialSource::File(p) => p
                .file_name()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| p.display().to_string()),
            MaterialSource::Analytic(n) => format!("{n} (analytic)"),
        }
    }

    /// A file-name stem for outputs derived from this material (`grey matte` → `grey-matte`).
    pub fn file_stem(&self) -> String {
        let raw = match self {
            MaterialSource::Reference(n) | MaterialSource::Analytic(n) => n.clone(),
            MaterialSource::File(p) => p
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "material".into()),
        };
        let s: String = raw
            .chars()
            .map(|c| {
                if c.is_alphanumeric() || c == '-' || c == '_' {
                    c
                } else {
                    '-'
                }
            })
            .collect();
        if s.is_empty() { "material".into() } else { s }
    }
}

/// Everything about the UI that survives a restart.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct UiState {
    /// Key light direction, view space (towards the light), unit.
    pub light_dir: [f32; 3],
    /// Key light irradiance (white).
    pub light_intensity: f32,
    /// Exposure in stops.
    pub exposure_ev: f32,
    /// A dim fill light from the opposite side.
    pub fill_light: bool,
    /// Light with the environment map (integrated over the sphere of directions, refined while
    /// idle) and show it behind the sphere.
    pub env_enabled: bool,
    /// An EXR lat-long map to use instead of the built-in sky.
    pub env_path: Option<PathBuf>,
    /// Environment light multiplier.
    pub env_intensity: f32,
    /// Show the edited sphere path traced on the CPU (refined in the background while idle)
    /// instead of the GPU preview.
    pub path_traced: bool,
    /// Side by side or split.
    pub compare: CompareMode,
    /// Split mode: where the wipe divides the sphere (0 = all edited, 1 = all original),
    /// as a fraction of its width from the left.
    pub split: f32,
    /// Vertical scale of the lobe plot.
    pub plot_scale: PlotScale,
    /// Show developer details (backend, timings) in the status bar.
    pub show_details: bool,
    /// Incidence angle of the lobe plot, degrees.
    pub polar_theta_in_deg: f32,
    /// "Hold other attributes" toggle.
    pub hold_others: bool,
    /// Weight of the hold.
    pub hold_weight: f32,
    /// The sliders pinned (their lock button): edits of the others hold them firmly.
    pub pinned: [bool; softpca_perceptual::attributes::ATTRIBUTE_COUNT],
    /// Edits keep the body colour (unless they ask for bright, metallic or tint).
    pub keep_body: bool,
    /// Highlight edits keep the class (metal or not).
    pub keep_class: bool,
    /// Attribute shown in the slice views (index in Table 1 order).
    pub slice_attribute: usize,
    /// The two axes of the slice views (PC indices 0..5).
    pub slice_axes: [usize; 2],
    /// Text of the "Open…" path field.
    pub open_path: String,
    /// The "Save MERL" path field (re-derived from the material's name when it changes).
    pub save_path: String,
    /// The export path field, without extension (re-derived like `save_path`).
    pub export_path: String,
    /// The material shown last.
    pub last_material: Option<MaterialSource>,
    /// Browser search text.
    pub browser_filter: String,
}

impl Default for UiState {
    fn default() -> Self {
        // brdf-core's CPU renderer's default key light (θ 35°, φ 50°, E = π), so exported
        // renders and `softpca render` agree out of the box.
        let key = brdf_core::render::DEFAULT_KEY_LIGHT;
        let l = key.direction_world();
        UiState {
            light_dir: [l.x as f32, l.y as f32, l.z as f32],
            light_intensity: key.irradiance[0] as f32,
            exposure_ev: 0.0,
            fill_light: false,
            env_enabled: false,
            env_path: None,
            env_intensity: 1.0,
            path_traced: false,
            compare: CompareMode::SideBySide,
            split: 0.5,
            plot_scale: PlotScale::Auto,
            show_details: false,
            polar_theta_in_deg: 30.0,
            hold_others: true,
            hold_weight: 0.1,
            pinned: [false; softpca_perceptual::attributes::ATTRIBUTE_COUNT],
            keep_body: true,
            keep_class: true,
            slice_attribute: 8,
            slice_axes: [0, 1],
            open_path: String::new(),
            save_path: String::new(),
            export_path: String::new(),
            last_material: None,
            browser_filter: String::new(),
        }
    }
}

/// Key under which eframe stores [`UiState`].
pub const STORAGE_KEY: &str = "softpca-editor-ui-state";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ui_state_round_trips_and_tolerates_missing_fields() {
        let mut s = UiState {
            exposure_ev: 1.5,
            compare: CompareMode::Split,
            ..UiState::default()
        };
        s.last_material = Some(MaterialSource::Reference("gold-metallic-paint".into()));
        let json = serde_json::to_string(&s).expect("ser");
        let back: UiState = serde_json::from_str(&json).expect("de");
        assert_eq!(back, s);
        let partial: UiState = serde_json::from_str(r#"{"exposure_ev": 2.0}"#).expect("partial");
        assert_eq!(partial.exposure_ev, 2.0);
        assert_eq!(partial.compare, CompareMode::SideBySide);
        // The former "AB" toggle reads as the split view.
        let old: UiState = serde_json::from_str(r#"{"compare": "AB"}"#).expect("old");
        assert_eq!(old.compare, CompareMode::Split);
        assert_eq!(
            MaterialSource::Analytic("grey matte".into()).file_stem(),
            "grey-matte"
        );
        assert_eq!(
            MaterialSource::File("/x/blue acrylic.binary".into()).file_stem(),
            "blue-acrylic"
        );
    }
}
