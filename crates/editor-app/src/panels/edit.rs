//! The edit panel (right-hand side): the specularity gauge (or why editing is unavailable), the
//! hold control, the 14 sliders and the lobe plot.

use super::Action;
use super::sliders::Shortfall;
use crate::backend::EditBackend;
use crate::state::UiState;
use brdf_core::bxdf::Bxdf;
use brdf_core::table::BrdfTable;
use softpca_perceptual::attributes::ATTRIBUTE_COUNT;

/// What the edit panel draws with.
pub struct EditInputs<'a> {
    /// The editing backend of the loaded material (`None`: nothing to edit).
    pub backend: Option<&'a dyn EditBackend>,
    /// Why there is nothing to edit (shown instead of the gauge when `backend` is `None`).
    pub unavailable: &'a str,
    /// The material as loaded (the lobe plot's dashed curve).
    pub original: Option<&'a BrdfTable>,
    /// The last edit, when it stopped short (the slider's ghost mark).
    pub shortfall: Option<&'a Shortfall>,
    /// The panel's width, points.
    pub width: f32,
}

/// Draw the edit panel; the hold, slider selection and plot settings live in `s`.
pub fn edit_panel(ui: &mut egui::Ui, inputs: &EditInputs<'_>, s: &mut UiState) -> Vec<Action> {
    // The rails take what the rows leave (a scroll bar's width kept free on the right); what
    // the measured reserve misses is learnt from the last frame's overflow.
    let overflow_id = ui.scope_id().with("slider_row_overflow");
    let learnt: f32 = ui.data(|d| d.get_temp(overflow_id)).unwrap_or(0.0);
    let reserve = super::sliders::row_reserve(ui) + ui.spacing().scroll.bar_width + 4.0 + learnt;
    ui.spacing_mut().slider_width = (ui.available_width() - reserve).max(60.0);
    let right = ui.max_rect().right();
    let zeros = [0.0; ATTRIBUTE_COUNT];
    match inputs.backend {
        Some(backend) => {
            super::gauge::gauge(
                ui,
                backend.specularity(),
                backend.thresholds(),
                backend.active_basis(),
            );
        }
        None => {
            ui.label(egui::RichText::new(inputs.unavailable).color(super::status::WARN));
        }
    }
    ui.horizontal(|ui| {
        let hold_tip = "While you drag one slider, pull the others back towards their values \
                        at the start of the drag, so only what you drag changes much. The \
                        numbers beside the sliders show how far each moved.";
        ui.checkbox(&mut s.hold_others, "hold other attributes")
            .on_hover_text(hold_tip);
        if s.hold_others {
            let l = ui.label("weight").on_hover_text(
                "How strongly the others are held: 0 = free, 1 = strongly. A strong hold can \
                 stop the dragged attribute short of where you drag it.",
            );
            ui.add(
                egui::DragValue::new(&mut s.hold_weight)
                    .range(0.0..=1.0)
                    .speed(0.01),
            )
            .labelled_by(l.id)
            .on_hover_text("Hold weight, 0 to 1 (drag or type)");
        }
    });
    ui.horizontal(|ui| {
        ui.checkbox(&mut s.keep_body, "keep body colour")
            .on_hover_text(
                "Edits keep the material's colour away from the highlight (its lightness and hue), \
             so glossier fabric stays the same fabric with a highlight. Where the slider could \
             only go on by changing it, the edit stops and says so: untick to go on. Bright, \
             metallic and tint of reflections always may change it.",
            );
        ui.checkbox(&mut s.keep_class, "keep class").on_hover_text(
            "Glossy, strength and sharpness of reflections keep a non-metal from becoming a metal \
             (and a metal from stopping being one). Untick to let them.",
        );
    });
    let (values, original, enabled) = match inputs.backend {
        Some(b) => (b.attributes(), b.original_attributes(), true),
        None => (zeros, zeros, false),
    };
    let actions = super::sliders::sliders(
        ui,
        &super::sliders::SliderInputs {
            values: &values,
            original: &original,
            enabled,
            shortfall: inputs.shortfall,
        },
        &mut s.slice_attribute,
        &mut s.pinned,
    );
    let needed = (learnt + ui.min_rect().right() - right).max(0.0);
    if (needed - learnt).abs() > 0.5 {
        ui.data_mut(|d| d.insert_temp(overflow_id, needed));
        ui.ctx().request_repaint();
    }
    ui.separator();
    let orig_eval = inputs
        .original
        .map(|t| move |wi, wo| <BrdfTable as Bxdf>::eval(t, wo, wi));
    // The edit through the backend: no table is built for the plot.
    let edit_eval = inputs.backend.map(|b| move |wi, wo| b.eval(wo, wi));
    // The plot takes the panel's remaining height (no taller than it is wide).
    let height = (ui.available_height() - 70.0).clamp(140.0, ui.available_width().max(140.0));
    super::polar::polar_plot(
        ui,
        orig_eval.as_ref().map(|f| f as super::polar::BrdfEval<'_>),
        match &edit_eval {
            Some(f) => Some(f as super::polar::BrdfEval<'_>),
            None => orig_eval.as_ref().map(|f| f as _),
        },
        &mut s.polar_theta_in_deg,
        &mut s.plot_scale,
        height,
    );
    actions
}
