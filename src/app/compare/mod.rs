//! Compare mode: 2 to 4 views of the same volume, each the shared parameters
//! with its own overrides (the stage, the registry's keys marked `compare`:
//! density, steps, shadow steps, shadow mip, mode, shading; the iso value and
//! the TF), laid out side by side, in a 2x2 grid, as an A/B split with a
//! draggable divider, or as the amplified difference |A - B| with its PSNR.
//! The camera is linked across views unless unlinked; then each view keeps
//! its own.
//!
//! The toolbar and each view's overrides are [`panel`], the compare views' drawing
//! [`view`], the difference view's GPU pass and PSNR [`difference`], and each
//! view's PSNR against a many-step reference [`reference`].

pub mod difference;
pub mod panel;
pub mod reference;
pub mod view;

use std::collections::BTreeMap;

use crate::params::{Camera, Classification, RenderParams, Stage, Transfer};
use crate::registry::{self, Value};

use crate::app::view::MAX_VIEWS;
/// View names in the UI.
pub const VIEW_NAMES: [&str; MAX_VIEWS] = ["A", "B", "C", "D"];
/// Points between cells of the side-by-side and grid layouts.
pub const CELL_GAP: f32 = 2.0;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    /// 2..=4 views in a row.
    Row(usize),
    /// Four views in a 2x2 grid.
    Grid,
    /// A left of a draggable divider, B right of it, in one viewport.
    Split,
    /// |A - B| amplified, with the PSNR between A and B.
    Difference,
}

impl Layout {
    pub const ALL: [Layout; 6] = [Layout::Row(2), Layout::Row(3), Layout::Row(4), Layout::Grid, Layout::Split, Layout::Difference];

    pub fn title(self) -> &'static str {
        match self {
            Layout::Row(2) => "2 side by side",
            Layout::Row(3) => "3 side by side",
            Layout::Row(_) => "4 side by side",
            Layout::Grid => "2x2 grid",
            Layout::Split => "A/B split",
            Layout::Difference => "Difference |A - B|",
        }
    }

    /// The `--compare` name.
    pub fn name(self) -> &'static str {
        match self {
            Layout::Row(2) => "2",
            Layout::Row(3) => "3",
            Layout::Row(_) => "4",
            Layout::Grid => "grid",
            Layout::Split => "split",
            Layout::Difference => "diff",
        }
    }

    pub fn from_name(name: &str) -> Option<Layout> {
        Layout::ALL.into_iter().find(|l| l.name() == name)
    }

    /// Views the layout shows (their settings are editable).
    pub fn view_count(self) -> usize {
        match self {
            Layout::Row(n) => n.clamp(2, MAX_VIEWS),
            Layout::Grid => 4,
            Layout::Split | Layout::Difference => 2,
        }
    }

    /// Where each view goes inside `rect` for the tiled layouts (row, grid),
    /// `gap` apart; split and difference draw both views over the whole rect.
    pub fn cells(self, rect: egui::Rect, gap: f32) -> Vec<(usize, egui::Rect)> {
        match self {
            Layout::Row(n) => {
                let n = n.clamp(2, MAX_VIEWS);
                let w = (rect.width() - gap * (n - 1) as f32) / n as f32;
                (0..n)
                    .map(|i| {
                        let x = rect.min.x + i as f32 * (w + gap);
                        (i, egui::Rect::from_min_size(egui::pos2(x, rect.min.y), egui::vec2(w, rect.height())))
                    })
                    .collect()
            }
            Layout::Grid => {
                let size = egui::vec2((rect.width() - gap) / 2.0, (rect.height() - gap) / 2.0);
                (0..4)
                    .map(|i| {
                        let offset = egui::vec2((i % 2) as f32 * (size.x + gap), (i / 2) as f32 * (size.y + gap));
                        (i, egui::Rect::from_min_size(rect.min + offset, size))
                    })
                    .collect()
            }
            Layout::Split | Layout::Difference => vec![(0, rect), (1, rect)],
        }
    }
}

/// Per-view values that replace the shared ones; `None` (or no entry) keeps
/// the shared value.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overrides {
    /// The views' main axis (stage 4 against stage 5).
    pub stage: Option<Stage>,
    /// Values of the registry's overridable keys ([`registry::compare_rows`]), by key.
    pub values: BTreeMap<&'static str, Value>,
    /// The iso stage's value.
    pub iso_value: Option<f32>,
    /// A scalar volume's whole TF (TF A against TF B).
    pub transfer: Option<Transfer>,
}

impl Overrides {
    /// These overrides with `key` (a registry key) set to `value`.
    pub fn with(mut self, key: &str, value: Value) -> Self {
        let row = registry::param(key).unwrap_or_else(|| panic!("no parameter {key}"));
        self.values.insert(row.key, value);
        self
    }

    /// `shared` with these overrides applied (a key set by hand, as the
    /// shadow mip turning `shadow_mip_auto` off).
    pub fn apply(&self, shared: &RenderParams) -> RenderParams {
        let mut p = shared.clone();
        if let Some(v) = self.stage {
            p.stage = v;
        }
        for row in registry::compare_rows() {
            if let Some(&v) = self.values.get(row.key) {
                row.set_by_hand(&mut p, v);
            }
        }
        if let Some(v) = self.iso_value {
            p.iso_value = Some(v);
        }
        if let Some(v) = &self.transfer {
            p.transfer = v.clone();
        }
        p
    }

    /// Overrides that turn `shared` into `preset` for every overridable key
    /// where they differ.
    pub fn from_difference(shared: &RenderParams, preset: &RenderParams) -> Self {
        fn differs<T: PartialEq>(a: T, b: T) -> Option<T> {
            if a != b { Some(b) } else { None }
        }
        let values = registry::compare_rows()
            .filter_map(|row| {
                let (a, b) = (row.get(shared)?, row.get(preset)?);
                (!a.same(b)).then_some((row.key, b))
            })
            .collect();
        Self {
            stage: differs(shared.stage, preset.stage),
            values,
            iso_value: if shared.iso_value.map(f32::to_bits) != preset.iso_value.map(f32::to_bits) { preset.iso_value } else { None },
            transfer: differs(&shared.transfer, &preset.transfer).cloned(),
        }
    }

    /// A short summary for the view's caption ("stage 5, N 128").
    pub fn summary(&self) -> String {
        let mut parts = Vec::new();
        if let Some(s) = self.stage {
            parts.push(format!("stage {} {}", s.number(), s.name()));
        }
        for row in registry::compare_rows() {
            if let Some(&v) = self.values.get(row.key) {
                parts.push(row.caption(v));
            }
        }
        if let Some(v) = self.iso_value {
            parts.push(format!("iso {v}"));
        }
        if let Some(t) = &self.transfer {
            parts.push(match t.range {
                Some([lo, hi]) => format!("TF {lo}..{hi}"),
                None => "own TF".to_owned(),
            });
        }
        if parts.is_empty() { "shared".to_owned() } else { parts.join(", ") }
    }
}

/// One compare view's settings.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ViewSettings {
    pub overrides: Overrides,
    /// The view's own camera, used while cameras are unlinked.
    pub camera: Camera,
}

/// Everything about compare mode that undo covers and presets do not.
#[derive(Clone, Debug, PartialEq)]
pub struct CompareSettings {
    pub views: [ViewSettings; MAX_VIEWS],
    pub linked_camera: bool,
}

impl Default for CompareSettings {
    fn default() -> Self {
        Self { views: Default::default(), linked_camera: true }
    }
}

impl CompareSettings {
    /// The parameters view `index` renders with.
    pub fn view_params(&self, shared: &RenderParams, index: usize) -> RenderParams {
        let view = &self.views[index];
        let mut p = view.overrides.apply(shared);
        if !self.linked_camera {
            p.camera = view.camera.clone();
        }
        p
    }

    /// Links or unlinks the cameras; unlinking starts each view at the shared camera.
    pub fn set_linked(&mut self, linked: bool, shared_camera: &Camera) {
        if self.linked_camera && !linked {
            for v in &mut self.views {
                v.camera = shared_camera.clone();
            }
        }
        self.linked_camera = linked;
    }
}

/// Where a compare view was drawn last frame (tests read it).
#[derive(Clone, Copy, Debug)]
pub struct DrawnView {
    pub view: usize,
    pub rect: egui::Rect,
    /// Offscreen image size, pixels.
    pub size: [u32; 2],
}

/// Compare mode's state.
pub struct CompareState {
    pub enabled: bool,
    pub layout: Layout,
    pub settings: CompareSettings,
    /// Divider of the split view, as a fraction of the viewport width.
    pub split: f32,
    /// Amplification of |A - B| in the difference view.
    pub diff_gain: f32,
    /// The gain follows the difference ([`crate::metrics::fitted_gain`]) until the user sets it.
    pub diff_gain_auto: bool,
    /// The latest PSNR between A and B (difference view).
    pub psnr: Option<crate::app::compare::difference::PsnrResult>,
    /// Where each view was drawn last frame.
    pub drawn: Vec<DrawnView>,
    /// Each view's PSNR against a many-step reference of view A.
    pub reference: reference::ReferenceState,
}

impl CompareState {
    /// The "post vs pre-integrated" preset: A keeps its overrides with
    /// `classification = post`, B is A with `preintegrated` (and A's camera),
    /// shown as the difference view, measured against the reference.
    pub fn post_vs_preintegrated(&mut self) {
        let choice = |c: Classification| Value::Choice(c as usize);
        let a = self.settings.views[0].overrides.clone().with("classification", choice(Classification::Post));
        let b = a.clone().with("classification", choice(Classification::Preintegrated));
        let camera = self.settings.views[0].camera.clone();
        self.settings.views[0].overrides = a;
        self.settings.views[1] = ViewSettings { overrides: b, camera };
        self.enabled = true;
        self.layout = Layout::Difference;
        self.reference.enabled = true;
    }
}

impl Default for CompareState {
    fn default() -> Self {
        Self {
            enabled: false,
            layout: Layout::Row(2),
            settings: CompareSettings::default(),
            split: 0.5,
            diff_gain: 8.0,
            diff_gain_auto: true,
            psnr: None,
            drawn: Vec::new(),
            reference: reference::ReferenceState::default(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overrides_apply_on_top_of_the_shared_params() {
        let shared = RenderParams { steps: 64, ..Default::default() };
        let o = Overrides { stage: Some(Stage::Composite), ..Default::default() }.with("steps", Value::Int(256));
        let p = o.apply(&shared);
        assert_eq!((p.stage, p.steps, p.density), (Stage::Composite, 256, shared.density));
        let preset = RenderParams { stage: Stage::Box, shadow_mip: 1, ..shared.clone() };
        let back = Overrides::from_difference(&shared, &preset);
        assert_eq!(back, Overrides { stage: Some(Stage::Box), ..Default::default() }.with("shadow_mip", Value::Int(1)));
        assert_eq!(back.apply(&shared), preset);
        assert_eq!(Overrides::default().summary(), "shared");
        // TF A against TF B, shaded against unshaded, another iso value.
        let tf_b = Transfer { range: Some([100.0, 300.0]), opacity: vec![[0.0, 0.0], [1.0, 0.5]], ..Transfer::default() };
        let preset = RenderParams { transfer: tf_b.clone(), shading: true, iso_value: Some(150.0), ..shared.clone() };
        let back = Overrides::from_difference(&shared, &preset);
        assert_eq!(back.transfer.as_ref(), Some(&tf_b));
        assert_eq!(back.apply(&shared), preset);
        assert!(back.summary().contains("TF 100..300") && back.summary().contains("shaded"), "{}", back.summary());
    }

    #[test]
    fn unlinked_views_keep_their_cameras() {
        let shared = RenderParams::default();
        let mut s = CompareSettings::default();
        s.views[1].camera.yaw_deg = 40.0;
        assert_eq!(s.view_params(&shared, 1).camera, shared.camera, "linked: the shared camera");
        s.set_linked(false, &shared.camera);
        s.views[1].camera.yaw_deg = 40.0;
        assert_eq!(s.view_params(&shared, 1).camera.yaw_deg, 40.0);
        assert_eq!(s.view_params(&shared, 0).camera, shared.camera);
    }

    #[test]
    fn post_vs_preintegrated_makes_b_a_with_preintegration() {
        let shared = RenderParams { steps: 48, ..Default::default() };
        let mut c = CompareState::default();
        c.settings.views[0].overrides = Overrides::default().with("density", Value::Float(9.0));
        c.settings.views[1].overrides = Overrides { stage: Some(Stage::Box), ..Default::default() };
        c.post_vs_preintegrated();
        let (a, b) = (c.settings.view_params(&shared, 0), c.settings.view_params(&shared, 1));
        assert_eq!((a.classification, b.classification), (Classification::Post, Classification::Preintegrated));
        assert_eq!(RenderParams { classification: Classification::Post, ..b }, a, "B is A but for the classification");
        assert_eq!(a.density, 9.0);
        assert!(c.enabled && c.layout == Layout::Difference && c.reference.enabled);
    }

    #[test]
    fn cells_tile_the_rect() {
        let rect = egui::Rect::from_min_size(egui::pos2(10.0, 20.0), egui::vec2(302.0, 200.0));
        let cells = Layout::Row(2).cells(rect, 2.0);
        assert_eq!(cells[0].1, egui::Rect::from_min_size(egui::pos2(10.0, 20.0), egui::vec2(150.0, 200.0)));
        assert_eq!(cells[1].1.max, rect.max);
        let grid = Layout::Grid.cells(egui::Rect::from_min_size(egui::Pos2::ZERO, egui::vec2(102.0, 52.0)), 2.0);
        assert_eq!(grid[3].1, egui::Rect::from_min_max(egui::pos2(52.0, 27.0), egui::pos2(102.0, 52.0)));
        for l in Layout::ALL {
            assert_eq!(Layout::from_name(l.name()), Some(l));
        }
    }
}
