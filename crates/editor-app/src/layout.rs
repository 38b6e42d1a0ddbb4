//! The frame's geometry: how large the scaled views and the side panels are ([`LayoutSizes`]),
//! from the window or the central area's size. Pure functions of sizes; the frame that draws the
//! panels at these sizes is [`crate::frame`].

use crate::panels;

/// Sizes of the scaled views, points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LayoutSizes {
    /// Side of a preview sphere.
    pub sphere: f32,
    /// Side of a slice image.
    pub slice: f32,
    /// Width of the right-hand edit panel (sliders and plot).
    pub edit_panel: f32,
}

/// Space the preview's controls take below the spheres, points (labels and three control rows).
const PREVIEW_CONTROLS_H: f32 = 118.0;
/// Space the slice section takes besides the images (header, captions, ticks, legend), points.
const SLICE_EXTRA_H: f32 = 84.0;
/// Width of the material browser on the left, points (its default; it can be resized).
pub const BROWSER_W: f32 = 190.0;

/// Narrowest edit panel, points: the slider rows (button, a usable rail, value, the longest
/// label, the change column), the gauge with its badge and the lobe plot with its legend.
pub const EDIT_PANEL_MIN: f32 = 400.0;
/// Widest edit panel, points (longer rails stop helping beyond it).
pub const EDIT_PANEL_MAX: f32 = 900.0;
/// Height outside the central area (toolbar, status bar, margins), points, for estimates.
const CHROME_H: f32 = 88.0;
/// Width of the central area besides its two views (margins, spacing, scroll bar), points.
const CENTRAL_EXTRA_W: f32 = 40.0;

/// The edit panel's width for a `window` with a browser `browser_w` wide: the spheres and
/// slices are sized by the height first ([`view_side`]); the panel takes the width they cannot
/// use, at least 28 % of the window, within [`EDIT_PANEL_MIN`] … [`EDIT_PANEL_MAX`].
pub fn edit_panel_width(window: egui::Vec2, browser_w: f32) -> f32 {
    let central_h = window.y - CHROME_H;
    let side = ((central_h - PREVIEW_CONTROLS_H - SLICE_EXTRA_H) / 2.0).clamp(120.0, 720.0);
    let central_needed = 2.0 * (side + panels::slices::TICK_MARGIN) + CENTRAL_EXTRA_W;
    let spare = window.x - browser_w - central_needed;
    spare
        .max(window.x * 0.28)
        .clamp(EDIT_PANEL_MIN, EDIT_PANEL_MAX)
}

/// The side of the spheres and slices in a central area of `central` points: they share its
/// height (half each, after their controls) and fit its width two abreast.
pub fn view_side(central: egui::Vec2) -> f32 {
    let by_height = (central.y - PREVIEW_CONTROLS_H - SLICE_EXTRA_H) / 2.0;
    let by_width = (central.x - 16.0) / 2.0 - panels::slices::TICK_MARGIN;
    by_height.min(by_width).clamp(120.0, 720.0).floor()
}

/// The view sizes for a window of `window` points (toolbar, status bar and margins estimated;
/// the app itself measures its central area).
pub fn layout_sizes(window: egui::Vec2, browser_w: f32) -> LayoutSizes {
    let edit_panel = edit_panel_width(window, browser_w);
    let central = egui::vec2(
        window.x - browser_w - edit_panel - 40.0,
        window.y - 34.0 - 30.0 - 24.0,
    );
    let side = view_side(central);
    LayoutSizes {
        sphere: side,
        slice: side,
        edit_panel,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn views_scale_with_the_window_and_fit() {
        let sizes: Vec<LayoutSizes> = [(1000.0, 650.0), (1280.0, 800.0), (2560.0, 1440.0)]
            .iter()
            .map(|&(w, h)| layout_sizes(egui::vec2(w, h), BROWSER_W))
            .collect();
        assert!(sizes[0].sphere < sizes[1].sphere && sizes[1].sphere < sizes[2].sphere);
        // At a large window the edit panel grows too (longer rails, a taller plot) and the
        // width the views leave is small.
        assert!(sizes[2].edit_panel > sizes[1].edit_panel, "{sizes:?}");
        let unused = 2560.0 - BROWSER_W - sizes[2].edit_panel - 2.0 * sizes[2].sphere;
        assert!(unused < 0.15 * 2560.0, "{unused} pt unused: {sizes:?}");
        for (s, (w, h)) in sizes
            .iter()
            .zip([(1000.0, 650.0), (1280.0, 800.0), (2560.0, 1440.0)])
        {
            // Two spheres and two slices (with tick margins) fit the central width; spheres,
            // slices and their controls fit the height.
            let central_w = w - BROWSER_W - s.edit_panel;
            assert!(
                2.0 * (s.slice + panels::slices::TICK_MARGIN) < central_w,
                "{s:?}"
            );
            assert!(s.edit_panel >= EDIT_PANEL_MIN, "{s:?}");
            assert!(
                s.sphere + s.slice + PREVIEW_CONTROLS_H + SLICE_EXTRA_H < h - 64.0,
                "{s:?} at {w}×{h}"
            );
        }
    }
}
