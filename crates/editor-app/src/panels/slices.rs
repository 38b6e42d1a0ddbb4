//! PCA slice views (the paper's Figures 8–9): the selected attribute's prediction as a colour map
//! over the 2-D slice through the current point spanned by two chosen axes, the convex hull's
//! outline, the edit path, the basis switches and the current point. Clicking picks a point. The
//! inactive basis is dimmed.

pub mod geometry;

use super::Action;
use crate::backend::EditBackend;
use egui::{Color32, Pos2, Rect, Stroke, pos2, vec2};
use geometry::{
    active_lines, row_interval, section_extent, section_halfplanes, section_polygon, shadow_extent,
};
use softpca::Attribute;
use softpca::BasisKind;
use softpca_basis::basis::NUM_COORDS;
use softpca_basis::basis::PerBasis;
use softpca_edit::polytope::Vec5;

/// Cells per side of a slice image.
pub const SLICE_RES: usize = 64;

/// A computed slice: predictions and hull membership on a `SLICE_RES²` grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Slice {
    /// Basis.
    pub basis: BasisKind,
    /// Attribute.
    pub attribute: Attribute,
    /// Horizontal and vertical axes.
    pub axes: [usize; 2],
    /// The point the slice passes through.
    pub through: Vec5,
    /// Extent of the horizontal axis.
    pub x_range: (f64, f64),
    /// Extent of the vertical axis.
    pub y_range: (f64, f64),
    /// Row-major predictions, row 0 at the top (largest y).
    pub values: Vec<f64>,
    /// Row-major hull membership.
    pub inside: Vec<bool>,
    /// The hull's exact section by the slice plane (slice coordinates, counter-clockwise), when
    /// the backend gives its hull as half-spaces; `None` when membership was tested per cell.
    pub outline: Option<Vec<[f64; 2]>>,
    /// The hull's shadow on the plane (see [`EditBackend::hull_shadow`]), drawn dashed; the view
    /// is framed on it so it stays put while the point moves.
    pub shadow: Option<Vec<[f64; 2]>>,
}

impl Slice {
    /// Evaluate the slice.
    pub fn compute(
        backend: &dyn EditBackend,
        basis: BasisKind,
        attribute: Attribute,
        axes: [usize; 2],
    ) -> Slice {
        let through = backend.point(basis);
        let lines = backend
            .hull_polytope(basis)
            .map(|h| section_halfplanes(&h, &through, axes));
        let shadow = backend.hull_shadow(basis, axes);
        let (x_range, y_range) = shadow
            .as_ref()
            .and_then(|s| shadow_extent(s, &through, axes))
            .or_else(|| {
                lines
                    .as_ref()
                    .and_then(|l| section_extent(l, &through, axes))
            })
            .unwrap_or_else(|| {
                (
                    backend.axis_range(basis, axes[0]),
                    backend.axis_range(basis, axes[1]),
                )
            });
        let mut values = Vec::with_capacity(SLICE_RES * SLICE_RES);
        let mut inside = Vec::with_capacity(SLICE_RES * SLICE_RES);
        let xs: Vec<f64> = (0..SLICE_RES)
            .map(|c| cell_center(c, 0, x_range, y_range).0)
            .collect();
        let ys: Vec<f64> = (0..SLICE_RES)
            .map(|r| cell_center(0, r, x_range, y_range).1)
            .collect();
        let grid = backend.predict_plane(basis, attribute, &through, axes, &xs, &ys);
        let outline = lines.as_ref().map(|l| section_polygon(l, x_range, y_range));
        // Of the hull's facets only the few that bound the section decide membership in view.
        let active = lines
            .as_ref()
            .zip(outline.as_ref())
            .map(|(l, poly)| active_lines(l, poly));
        for row in 0..SLICE_RES {
            let (_, y) = cell_center(0, row, x_range, y_range);
            let interval = active.as_ref().map(|l| row_interval(l, y, 1e-9));
            for col in 0..SLICE_RES {
                let mut p = through;
                let (x, y) = cell_center(col, row, x_range, y_range);
                p[axes[0]] = x;
                p[axes[1]] = y;
                values.push(match &grid {
                    Some(g) => g[row * SLICE_RES + col],
                    None => backend.predict(basis, attribute, &p),
                });
                inside.push(match interval {
                    Some(iv) => iv.is_some_and(|(lo, hi)| lo <= x && x <= hi),
                    None => backend.in_hull(basis, &p),
                });
            }
        }
        Slice {
            basis,
            attribute,
            axes,
            through,
            x_range,
            y_range,
            values,
            inside,
            outline,
            shadow,
        }
    }

    /// Whether this slice shows what `(basis, attribute, axes, through)` asks for.
    pub fn matches(
        &self,
        basis: BasisKind,
        attribute: Attribute,
        axes: [usize; 2],
        through: &Vec5,
    ) -> bool {
        self.basis == basis
            && self.attribute == attribute
            && self.axes == axes
            && &self.through == through
    }

    /// The slice's RGBA image: colour map, hull outline in white, outside the hull darkened.
    pub fn image(&self, dimmed: bool) -> egui::ColorImage {
        let mut px = Vec::with_capacity(SLICE_RES * SLICE_RES);
        for row in 0..SLICE_RES {
            for col in 0..SLICE_RES {
                let i = row * SLICE_RES + col;
                let inside = self.inside[i];
                // The exact outline is drawn as a line when there is one.
                let edge = self.outline.is_none()
                    && [(0i32, 1i32), (1, 0), (0, -1), (-1, 0)]
                        .iter()
                        .any(|&(dc, dr)| {
                            let c = col as i32 + dc;
                            let r = row as i32 + dr;
                            c >= 0
                                && r >= 0
                                && (c as usize) < SLICE_RES
                                && (r as usize) < SLICE_RES
                                && self.inside[r as usize * SLICE_RES + c as usize] != inside
                        });
                let mut c = if edge && inside {
                    Color32::WHITE
                } else {
                    let c = colormap(self.values[i]);
                    if inside { c } else { c.gamma_multiply(0.45) }
                };
                if dimmed {
                    c = Color32::from_rgb(
                        (c.r() as u16 / 3 + 40) as u8,
                        (c.g() as u16 / 3 + 40) as u8,
                        (c.b() as u16 / 3 + 40) as u8,
                    );
                }
                px.push(c);
            }
        }
        egui::ColorImage::new([SLICE_RES, SLICE_RES], px)
    }
}

fn cell_center(col: usize, row: usize, x: (f64, f64), y: (f64, f64)) -> (f64, f64) {
    let u = (col as f64 + 0.5) / SLICE_RES as f64;
    let v = (row as f64 + 0.5) / SLICE_RES as f64;
    (x.0 + (x.1 - x.0) * u, y.1 - (y.1 - y.0) * v)
}

/// Screen position of slice coordinates.
pub fn to_screen(rect: Rect, x_range: (f64, f64), y_range: (f64, f64), x: f64, y: f64) -> Pos2 {
    let u = ((x - x_range.0) / (x_range.1 - x_range.0)) as f32;
    let v = ((y_range.1 - y) / (y_range.1 - y_range.0)) as f32;
    pos2(
        rect.left() + u * rect.width(),
        rect.top() + v * rect.height(),
    )
}

/// Slice coordinates of a screen position.
pub fn from_screen(rect: Rect, x_range: (f64, f64), y_range: (f64, f64), pos: Pos2) -> (f64, f64) {
    let u = f64::from((pos.x - rect.left()) / rect.width());
    let v = f64::from((pos.y - rect.top()) / rect.height());
    (
        x_range.0 + u * (x_range.1 - x_range.0),
        y_range.1 - v * (y_range.1 - y_range.0),
    )
}

/// A blue → cyan → green → yellow → red map of [0, 1] (warmer = larger, as in Figure 8).
pub fn colormap(v: f64) -> Color32 {
    const STOPS: [[f32; 3]; 5] = [
        [0.10, 0.15, 0.60],
        [0.10, 0.65, 0.85],
        [0.30, 0.80, 0.30],
        [0.95, 0.85, 0.20],
        [0.85, 0.15, 0.10],
    ];
    let t = if v.is_finite() {
        v.clamp(0.0, 1.0) as f32
    } else {
        0.0
    } * 4.0;
    let i = (t.floor() as usize).min(3);
    let f = t - i as f32;
    let a = STOPS[i];
    let b = STOPS[i + 1];
    let c = |k: usize| ((a[k] + (b[k] - a[k]) * f) * 255.0) as u8;
    Color32::from_rgb(c(0), c(1), c(2))
}

/// Keeps the textures and the last computed slices of both views.
#[derive(Default)]
pub struct SliceViews {
    slices: PerBasis<Option<Slice>>,
    textures: PerBasis<Option<egui::TextureHandle>>,
    dimmed: PerBasis<bool>,
    /// The slice was recomputed since its texture was last drawn.
    image_stale: PerBasis<bool>,
}

/// What [`SliceViews::refresh`] did with one view.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Refresh {
    /// The slice already showed what was asked.
    Current,
    /// The slice was recomputed.
    Computed,
    /// Only the point moved and recomputing was not allowed this frame: the slice through the
    /// point before stays on screen (the current point is drawn where it is now).
    Deferred,
}

impl SliceViews {
    /// The last computed slice of a basis (tests inspect it).
    pub fn slice(&self, basis: BasisKind) -> Option<&Slice> {
        self.slices[basis].as_ref()
    }

    /// Bring both slices up to date for `attribute` over `axes`. The slice of the basis in use
    /// is always recomputed when stale; the other one, when only its point moved (a drag), is
    /// recomputed on a frame where the first one did not need it, so a dragged slider pays for
    /// one slice a frame and the other catches up when the drag pauses. Returns what happened
    /// to each (a deferred one asks for another frame).
    pub fn refresh(
        &mut self,
        ctx: &egui::Context,
        backend: &dyn EditBackend,
        attribute: Attribute,
        axes: [usize; 2],
    ) -> PerBasis<Refresh> {
        let active = backend.active_basis();
        let mut out = PerBasis::new(Refresh::Current, Refresh::Current);
        out[active] = self.refresh_one(backend, active, attribute, axes, true);
        let other = active.other();
        out[other] = self.refresh_one(
            backend,
            other,
            attribute,
            axes,
            out[active] != Refresh::Computed,
        );
        if out[other] == Refresh::Deferred {
            ctx.request_repaint();
        }
        out
    }

    fn refresh_one(
        &mut self,
        backend: &dyn EditBackend,
        basis: BasisKind,
        attribute: Attribute,
        axes: [usize; 2],
        may_compute: bool,
    ) -> Refresh {
        let through = backend.point(basis);
        let Some(old) = &self.slices[basis] else {
            return self.compute(backend, basis, attribute, axes);
        };
        if old.matches(basis, attribute, axes, &through) {
            return Refresh::Current;
        }
        let only_moved = old.basis == basis && old.attribute == attribute && old.axes == axes;
        if only_moved && !may_compute {
            return Refresh::Deferred;
        }
        self.compute(backend, basis, attribute, axes)
    }

    fn compute(
        &mut self,
        backend: &dyn EditBackend,
        basis: BasisKind,
        attribute: Attribute,
        axes: [usize; 2],
    ) -> Refresh {
        self.slices[basis] = Some(Slice::compute(backend, basis, attribute, axes));
        self.image_stale[basis] = true;
        Refresh::Computed
    }

    /// Draw one view of `side` points (as [`SliceViews::refresh`] left it); returns a pick
    /// action on click.
    pub fn view(
        &mut self,
        ui: &mut egui::Ui,
        backend: &dyn EditBackend,
        basis: BasisKind,
        attribute: Attribute,
        axes: [usize; 2],
        side: f32,
    ) -> Option<Action> {
        let through = backend.point(basis);
        let dimmed = backend.active_basis() != basis;
        let slice = self.slices[basis].as_ref()?;
        if self.image_stale[basis] || self.dimmed[basis] != dimmed || self.textures[basis].is_none()
        {
            let img = slice.image(dimmed);
            match &mut self.textures[basis] {
                Some(t) => t.set(img, egui::TextureOptions::NEAREST),
                None => {
                    self.textures[basis] = Some(ui.ctx().load_texture(
                        format!("slice-{}", basis.label()),
                        img,
                        egui::TextureOptions::NEAREST,
                    ))
                }
            }
            self.dimmed[basis] = dimmed;
            self.image_stale[basis] = false;
        }
        // Caption above, tick labels left and below: all outside the clickable image.
        let title = format!(
            "{}{}",
            basis.label(),
            if dimmed { " (not in use)" } else { " (in use)" }
        );
        ui.label(egui::RichText::new(title).small().strong())
            .on_hover_text(match basis {
                BasisKind::Full => "The full PCA space: built from all 100 measured materials",
                BasisKind::Soft => {
                    "The soft PCA space: built from the diffuse materials only (better for matte \
                     ones)"
                }
            });
        let (outer, _) = ui.allocate_exact_size(
            vec2(side + TICK_MARGIN, side + TICK_MARGIN_BOTTOM),
            egui::Sense::hover(),
        );
        let rect = Rect::from_min_size(outer.min + vec2(TICK_MARGIN, 0.0), vec2(side, side));
        let response = ui.interact(
            rect,
            ui.scope_id().with(("slice", basis)),
            egui::Sense::click(),
        );
        let painter = ui.painter_at(rect);
        if let Some(t) = &self.textures[basis] {
            painter.image(
                t.id(),
                rect,
                Rect::from_min_max(pos2(0.0, 0.0), pos2(1.0, 1.0)),
                Color32::WHITE,
            );
        }
        let (xr, yr) = (slice.x_range, slice.y_range);
        if let Some(shadow) = slice.shadow.as_ref().filter(|p| p.len() >= 3) {
            let mut pts: Vec<Pos2> = shadow
                .iter()
                .map(|p| to_screen(rect, xr, yr, p[0], p[1]))
                .collect();
            pts.push(pts[0]);
            painter.extend(egui::Shape::dashed_line(
                &pts,
                Stroke::new(1.0, Color32::from_gray(200)),
                4.0,
                3.0,
            ));
        }
        if let Some(poly) = slice.outline.as_ref().filter(|p| p.len() >= 3) {
            let pts: Vec<Pos2> = poly
                .iter()
                .map(|p| to_screen(rect, xr, yr, p[0], p[1]))
                .collect();
            painter.add(egui::Shape::closed_line(
                pts,
                Stroke::new(1.5, Color32::WHITE),
            ));
        }
        let path = backend.path(basis);
        if path.len() >= 2 {
            let pts: Vec<Pos2> = path
                .iter()
                .map(|p| to_screen(rect, xr, yr, p[axes[0]], p[axes[1]]))
                .collect();
            painter.add(egui::Shape::line(
                pts,
                Stroke::new(2.0, Color32::from_rgb(30, 60, 255)),
            ));
        }
        for ev in backend.switch_events() {
            let p = if ev.from == basis {
                ev.at_from
            } else if ev.to == basis {
                ev.at_to
            } else {
                continue;
            };
            let s = to_screen(rect, xr, yr, p[axes[0]], p[axes[1]]);
            painter.rect_stroke(
                Rect::from_center_size(s, vec2(8.0, 8.0)),
                0.0,
                Stroke::new(2.0, Color32::from_rgb(255, 0, 255)),
                egui::StrokeKind::Middle,
            );
        }
        let cur = to_screen(rect, xr, yr, through[axes[0]], through[axes[1]]);
        painter.circle(cur, 5.0, Color32::WHITE, Stroke::new(2.0, Color32::BLACK));
        draw_ticks(ui, outer, rect, xr, yr, axes);
        let response = response.on_hover_text(format!(
            "{} over PC{} × PC{} of the {} space through the current material (white dot). \
             Click to move the material there.",
            attribute.label(),
            axes[0] + 1,
            axes[1] + 1,
            basis.label()
        ));
        if response.clicked()
            && let Some(pos) = response.interact_pointer_pos()
        {
            let (x, y) = from_screen(rect, xr, yr, pos);
            let mut p = through;
            p[axes[0]] = x;
            p[axes[1]] = y;
            return Some(Action::JumpTo { basis, point: p });
        }
        None
    }
}

/// Left margin of a slice view (tick labels), points.
pub const TICK_MARGIN: f32 = 34.0;
/// Bottom margin of a slice view (tick labels), points.
pub const TICK_MARGIN_BOTTOM: f32 = 14.0;

/// Round tick values covering `range` (2–6 of them, steps of 1, 2 or 5 × 10ᵏ).
pub fn nice_ticks(range: (f64, f64)) -> Vec<f64> {
    let (lo, hi) = (range.0.min(range.1), range.0.max(range.1));
    let span = hi - lo;
    if !(span > 0.0 && span.is_finite()) {
        return Vec::new();
    }
    let raw = span / 4.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| span / s <= 5.0)
        .unwrap_or(10.0 * mag);
    let mut t = (lo / step).ceil() * step;
    let mut out = Vec::new();
    while t <= hi + 1e-9 * span && out.len() < 8 {
        out.push(if t.abs() < 1e-9 * span { 0.0 } else { t });
        t += step;
    }
    out
}

fn draw_ticks(
    ui: &egui::Ui,
    outer: Rect,
    rect: Rect,
    xr: (f64, f64),
    yr: (f64, f64),
    axes: [usize; 2],
) {
    let p = ui.painter_at(outer);
    let font = egui::FontId::proportional(10.0);
    let col = ui.visuals().weak_text_color();
    let stroke = Stroke::new(1.0, col);
    let fmt = |v: f64| {
        format!("{v:.2}")
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string()
    };
    for x in nice_ticks(xr) {
        let s = to_screen(rect, xr, yr, x, yr.0);
        p.line_segment(
            [pos2(s.x, rect.bottom()), pos2(s.x, rect.bottom() + 3.0)],
            stroke,
        );
        p.text(
            pos2(s.x, rect.bottom() + 2.0),
            egui::Align2::CENTER_TOP,
            fmt(x),
            font.clone(),
            col,
        );
    }
    for y in nice_ticks(yr) {
        let s = to_screen(rect, xr, yr, xr.0, y);
        p.line_segment(
            [pos2(rect.left() - 3.0, s.y), pos2(rect.left(), s.y)],
            stroke,
        );
        p.text(
            pos2(rect.left() - 4.0, s.y),
            egui::Align2::RIGHT_CENTER,
            fmt(y),
            font.clone(),
            col,
        );
    }
    p.text(
        pos2(rect.right(), rect.bottom() + 2.0),
        egui::Align2::RIGHT_TOP,
        format!("PC{}", axes[0] + 1),
        font.clone(),
        ui.visuals().text_color(),
    );
    p.text(
        pos2(outer.left(), rect.top()),
        egui::Align2::LEFT_TOP,
        format!("PC{}", axes[1] + 1),
        font,
        ui.visuals().text_color(),
    );
}

/// The slice header: which attribute the slices show and the axis pickers.
pub fn slice_header(ui: &mut egui::Ui, attribute: Attribute, axes: &mut [usize; 2]) {
    ui.horizontal_wrapped(|ui| {
        ui.label(egui::RichText::new(format!("Slices of {}", attribute.label())).strong())
            .on_hover_text(
                "Each slice is a plane of a PCA space through the current material, coloured by \
                 the selected attribute (pick it with the round buttons beside the sliders). \
                 White line: where the measured materials end; dashed: their extent seen from \
                 above; blue: the last edit's path; magenta squares: basis switches.",
            );
        for (k, name, tip) in [
            (
                0usize,
                "x axis",
                "The principal component along the slices' horizontal axis",
            ),
            (
                1,
                "y axis",
                "The principal component along the slices' vertical axis",
            ),
        ] {
            egui::ComboBox::new(("slice_axis", k), name)
                .selected_text(format!("PC{}", axes[k] + 1))
                .show_ui(ui, |ui| {
                    for d in 0..NUM_COORDS {
                        ui.selectable_value(&mut axes[k], d, format!("PC{}", d + 1));
                    }
                })
                .response
                .on_hover_text(tip);
        }
        if axes[0] == axes[1] {
            axes[1] = (axes[0] + 1) % NUM_COORDS;
        }
    });
}

/// The colour legend of the slices: the colour map over [0, 1] with labels, `width` points.
pub fn colour_legend(ui: &mut egui::Ui, attribute: Attribute, width: f32) {
    ui.horizontal(|ui| {
        ui.label(egui::RichText::new(format!("{}:", attribute.label())).small());
        let (rect, resp) =
            ui.allocate_exact_size(vec2(width.max(60.0), 12.0), egui::Sense::hover());
        let p = ui.painter_at(rect);
        let n = 32;
        for i in 0..n {
            let x0 = rect.left() + rect.width() * i as f32 / n as f32;
            let x1 = rect.left() + rect.width() * (i + 1) as f32 / n as f32;
            p.rect_filled(
                Rect::from_min_max(pos2(x0, rect.top()), pos2(x1 + 0.5, rect.bottom())),
                0.0,
                colormap((i as f64 + 0.5) / n as f64),
            );
        }
        resp.on_hover_text("Colour of the attribute's predicted value, from 0 (left) to 1 (right)");
        ui.label(egui::RichText::new("0 … 1").small());
        ui.label(
            egui::RichText::new("darker: outside the measured materials")
                .small()
                .weak(),
        );
    });
}

/// The slice section: the header (attribute and axes, kept in `s`), both views of `side` points
/// (full left, soft right) when there is a `backend`, and the colour legend. Returns a pick.
pub fn slice_section(
    ui: &mut egui::Ui,
    views: &mut SliceViews,
    backend: Option<&dyn EditBackend>,
    s: &mut crate::state::UiState,
    side: f32,
) -> Vec<Action> {
    let mut actions = Vec::new();
    let attribute = Attribute::ALL[s
        .slice_attribute
        .min(softpca_perceptual::attributes::ATTRIBUTE_COUNT - 1)];
    slice_header(ui, attribute, &mut s.slice_axes);
    let Some(backend) = backend else {
        return actions;
    };
    let axes = s.slice_axes;
    views.refresh(ui.ctx(), backend, attribute, axes);
    ui.horizontal_top(|ui| {
        for basis in BasisKind::BOTH {
            ui.vertical(|ui| {
                actions.extend(views.view(ui, backend, basis, attribute, axes, side));
            });
        }
    });
    colour_legend(ui, attribute, side * 0.6);
    actions
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::fake::FakeBackend;
    use brdf_core::{merl::Grid, table::BrdfTable};
    use std::sync::Arc;

    #[test]
    fn screen_mapping_round_trips() {
        let rect = Rect::from_min_size(pos2(10.0, 20.0), vec2(200.0, 200.0));
        let (x, y) = from_screen(
            rect,
            (-1.0, 2.0),
            (0.0, 4.0),
            to_screen(rect, (-1.0, 2.0), (0.0, 4.0), 0.5, 3.0),
        );
        assert!((x - 0.5).abs() < 1e-5 && (y - 3.0).abs() < 1e-5);
    }

    /// The fake backend on a small constant table.
    fn fake() -> FakeBackend {
        FakeBackend::new(Arc::new(BrdfTable::constant(
            Grid::new(4, 4, 8).expect("grid"),
            [0.1; 3],
            None,
        )))
    }

    #[test]
    fn slice_matches_backend_predictions_and_hull() {
        let b = fake();
        let s = Slice::compute(&b, BasisKind::Full, Attribute::Glossy, [0, 2]);
        assert_eq!(s.values.len(), SLICE_RES * SLICE_RES);
        let (row, col) = (10, 50);
        let (x, y) = cell_center(col, row, s.x_range, s.y_range);
        let mut p = b.point(BasisKind::Full);
        p[0] = x;
        p[2] = y;
        assert_eq!(
            s.values[row * SLICE_RES + col],
            b.predict(BasisKind::Full, Attribute::Glossy, &p)
        );
        // The fake's hull is the unit ball: the slice centre is inside, the corners outside.
        assert!(s.inside[(SLICE_RES / 2) * SLICE_RES + SLICE_RES / 2]);
        assert!(!s.inside[0]);
        let img = s.image(false);
        assert!(img.pixels.contains(&Color32::WHITE), "hull outline drawn");
    }

    /// While the point moves every frame, the slice in use follows it and the other one waits
    /// for a frame without a move (asking for that frame); a new attribute recomputes both.
    #[test]
    fn the_unused_slice_catches_up_when_the_point_stops() {
        let mut b = fake();
        let ctx = egui::Context::default();
        let mut views = SliceViews::default();
        let (attr, axes) = (Attribute::Glossy, [0, 1]);
        let both = |r: PerBasis<Refresh>| [r[BasisKind::Full], r[BasisKind::Soft]];
        let got = views.refresh(&ctx, &b, attr, axes);
        assert_eq!(both(got), [Refresh::Computed; 2], "first frame: both drawn");
        assert_eq!(
            both(views.refresh(&ctx, &b, attr, axes)),
            [Refresh::Current; 2]
        );
        for _ in 0..3 {
            let _ = ctx.run_ui(egui::RawInput::default(), |_| {});
        }
        assert!(!ctx.has_requested_repaint(), "nothing deferred yet");
        let before = b.point(BasisKind::Full);
        b.edit(Attribute::Glossy, 0.9, &crate::backend::Holds::others(0.0))
            .expect("edit");
        let active = b.active_basis();
        let other = active.other();
        assert_ne!(b.point(active), before, "the edit moves the point");
        let got = views.refresh(&ctx, &b, attr, axes);
        assert_eq!(got[active], Refresh::Computed);
        assert_eq!(got[other], Refresh::Deferred);
        assert_eq!(views.slice(other).map(|s| s.through), Some(before));
        assert!(
            ctx.has_requested_repaint(),
            "a deferred slice asks for a frame"
        );
        let got = views.refresh(&ctx, &b, attr, axes);
        assert_eq!(got[active], Refresh::Current);
        assert_eq!(got[other], Refresh::Computed);
        assert_eq!(views.slice(other).map(|s| s.through), Some(b.point(other)));
        b.edit(Attribute::Glossy, 0.2, &crate::backend::Holds::others(0.0))
            .expect("edit");
        let got = views.refresh(&ctx, &b, Attribute::Metallic, axes);
        assert_eq!(
            both(got),
            [Refresh::Computed; 2],
            "a new attribute: both at once"
        );
    }

    #[test]
    fn nice_ticks_are_round_and_inside() {
        let t = nice_ticks((0.0, 1.0));
        let want = [0.0, 0.2, 0.4, 0.6, 0.8, 1.0];
        assert_eq!(t.len(), want.len(), "{t:?}");
        assert!(
            t.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-12),
            "{t:?}"
        );
        let t = nice_ticks((-0.37, 1.23));
        assert!(t.len() >= 2 && t.len() <= 6, "{t:?}");
        assert!(t.iter().all(|v| (-0.37..=1.23).contains(v)));
        assert!(nice_ticks((1.0, 1.0)).is_empty());
    }

    #[test]
    fn colormap_is_cold_to_warm() {
        let lo = colormap(0.0);
        let hi = colormap(1.0);
        assert!(lo.b() > lo.r() && hi.r() > hi.b());
    }
}
