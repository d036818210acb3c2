//! The side panel's "Cut and labels" section (SPEC §8): the crop box (a
//! toggle, per-axis min and max, reset), the clip planes (add up to six,
//! remove, enable, normal and offset, align to the view), and the label
//! volume with its table (colour, visibility, opacity, name per label;
//! only labels, show all, hide all, the mix). Every edit changes the
//! parameters, so it is one undo step and marks the preset modified.
//!
//! What the parameters do not hold lives in [`CutUi`]: the crop box while
//! the toggle is off, and disabled clip planes (SPEC: only enabled planes are
//! in `params.clip`). [`CutUi::follow`] keeps it in step with parameters
//! that change elsewhere (undo, a preset).
//!
//! The handles drawn over the view are [`overlay`], label volumes [`labels`].

pub mod labels;
pub mod overlay;

use egui::RichText;
use glam::{DVec3, Vec3};

use crate::camera::CameraFrame;
use crate::cut::labels::{LabelVolume, palette_color};
use crate::cut::{ClipPlane, Crop, Labels, MAX_CLIP_PLANES};
use crate::params::RenderParams;

use crate::app::action::Action;
use crate::app::cut::labels::LabelsState;
use crate::app::volumes::CpuVolume;

/// Height of the label table before it scrolls, points.
const LABEL_TABLE_HEIGHT: f32 = 180.0;

/// A clip plane of the list; a disabled one is not in `params.clip`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClipEntry {
    pub plane: ClipPlane,
    pub enabled: bool,
}

/// The section's state beyond the parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct CutUi {
    /// Whether the crop box applies (off: `params.crop` is the whole volume).
    pub crop_enabled: bool,
    /// The box the toggle applies (kept while it is off).
    pub crop_box: Crop,
    /// Every clip plane, enabled or not, in the list's order.
    pub planes: Vec<ClipEntry>,
    /// Draw the crop box and clip planes with their handles over the view.
    pub show_handles: bool,
    /// Open the section next frame (a preset's label volume arrived).
    pub reveal: bool,
}

impl Default for CutUi {
    fn default() -> Self {
        Self { crop_enabled: false, crop_box: Crop::default(), planes: Vec::new(), show_handles: true, reveal: false }
    }
}

impl CutUi {
    /// The enabled planes, as `params.clip` holds them.
    pub fn enabled_planes(&self) -> Vec<ClipPlane> {
        self.planes.iter().filter(|e| e.enabled).map(|e| e.plane).collect()
    }

    /// Takes in parameters changed elsewhere (undo, redo, a preset): a crop
    /// box turns the toggle on, the whole volume in place of the toggle's
    /// box turns it off (the box kept for the toggle), and clip planes that
    /// are not the enabled ones of the list replace them (disabled planes stay).
    pub fn follow(&mut self, params: &RenderParams) {
        if !params.crop.is_whole() {
            self.crop_enabled = true;
            self.crop_box = params.crop;
        } else if self.crop_enabled && self.crop_box != params.crop {
            self.crop_enabled = false;
        }
        if self.enabled_planes() != params.clip {
            let disabled: Vec<ClipEntry> = self.planes.iter().filter(|e| !e.enabled && !params.clip.contains(&e.plane)).copied().collect();
            self.planes = params.clip.iter().map(|&plane| ClipEntry { plane, enabled: true }).collect();
            self.planes.extend(disabled.into_iter().take(MAX_CLIP_PLANES.saturating_sub(params.clip.len())));
        }
    }

    /// Writes the list's enabled planes into the parameters.
    pub fn apply_planes(&self, params: &mut RenderParams) {
        params.clip = self.enabled_planes();
    }

    /// Turns the crop box on or off.
    pub fn set_crop_enabled(&mut self, params: &mut RenderParams, on: bool) {
        self.crop_enabled = on;
        params.crop = if on { self.crop_box } else { Crop::default() };
    }
}

/// World box `[-h, h]` of a volume with half extent `h`.
pub fn world_box(half: Vec3) -> (DVec3, DVec3) {
    (-half.as_dvec3(), half.as_dvec3())
}

/// The plane through the camera's target facing its forward direction
/// ("align to view": the normal is the view direction, through the view's centre).
pub fn plane_facing_view(camera: &crate::params::Camera) -> ClipPlane {
    let frame = CameraFrame::new(camera, 1, 1);
    let normal = frame.forward;
    ClipPlane { normal: normal.as_vec3(), offset: normal.dot(camera.target.as_dvec3()) as f32 }
}

/// A new plane for the list: across the middle of the crop box, facing +x
/// (or the next axis the planes so far do not face).
pub fn new_plane(existing: &[ClipEntry], half: Vec3, crop: &Crop) -> ClipPlane {
    let axes = [Vec3::X, Vec3::Y, Vec3::Z];
    let axis = axes.into_iter().position(|a| !existing.iter().any(|e| e.plane.normal.normalize_or_zero() == a)).unwrap_or(0);
    let (lo, hi) = world_box(half);
    let centre = lo + (crop.min.as_dvec3() + crop.max.as_dvec3()) * 0.5 * (hi - lo);
    ClipPlane { normal: axes[axis], offset: centre[axis] as f32 }
}

/// Sets label `l`'s entry of a `(label, value)` list, or drops it when
/// `value` is the default.
fn set_entry<T: PartialEq + Clone>(list: &mut Vec<(u32, T)>, l: u32, value: T, default: &T) {
    list.retain(|(k, _)| *k != l);
    if value != *default {
        list.push((l, value));
        list.sort_by_key(|(k, _)| *k);
    }
}

/// Label `l`'s colour as the frame uses it (its entry, else the palette's).
pub fn label_color(labels: &Labels, l: u32) -> [f32; 3] {
    labels.colors.iter().find(|(k, _)| *k == l).map_or_else(|| palette_color(l), |&(_, c)| c)
}

/// Label `l`'s opacity factor entry (1 without one).
pub fn label_opacity(labels: &Labels, l: u32) -> f32 {
    labels.opacity.iter().find(|(k, _)| *k == l).map_or(1.0, |&(_, f)| f)
}

/// Label `l`'s name (empty without one).
pub fn label_name(labels: &Labels, l: u32) -> &str {
    labels.names.iter().find(|(k, _)| *k == l).map_or("", |(_, n)| n.as_str())
}

/// Shows label `l` (`true`) or hides it.
pub fn set_label_visible(labels: &mut Labels, l: u32, visible: bool) {
    labels.hidden.retain(|&k| k != l);
    if !visible {
        labels.hidden.push(l);
        labels.hidden.sort_unstable();
    }
}

/// The section: the crop box and clip planes edit `params` (and `cut`);
/// opening or clearing a label volume is the [`Action`] returned.
pub fn section(
    params: &mut RenderParams,
    cut: &mut CutUi,
    labels: &mut LabelsState,
    cpu: Option<&CpuVolume>,
    ui: &mut egui::Ui,
) -> Option<Action> {
    cut.follow(params);
    let Some(cpu) = cpu else {
        ui.label("No volume loaded");
        return None;
    };
    let half = cpu.volume.box_half_extent();
    crop_rows(params, cut, cpu.volume.dims, ui);
    ui.separator();
    clip_rows(params, cut, half, ui);
    ui.separator();
    label_rows(params, labels, cpu.volume.labels.as_deref(), ui)
}

fn crop_rows(params: &mut RenderParams, cut: &mut CutUi, dims: [u32; 3], ui: &mut egui::Ui) {
    ui.horizontal(|ui| {
        let mut on = cut.crop_enabled;
        if ui.checkbox(&mut on, "Crop box").on_hover_text("Keep only the box below (texture coordinates, 0-1 per axis)").changed() {
            cut.set_crop_enabled(params, on);
        }
        if ui.add_enabled(cut.crop_enabled && !params.crop.is_whole(), egui::Button::new("Reset box")).clicked() {
            cut.crop_box = Crop::default();
            params.crop = Crop::default();
        }
        ui.checkbox(&mut cut.show_handles, "Handles in the view")
            .on_hover_text("Drag a face's handle to move it (Shift: whole voxels); a plane's handle moves it along its normal");
    });
    if !cut.crop_enabled {
        return;
    }
    let mut crop = cut.crop_box;
    egui::Grid::new("crop box").num_columns(4).show(ui, |ui| {
        ui.label("");
        ui.label("min");
        ui.label("max");
        ui.label(RichText::new("voxels").weak());
        ui.end_row();
        for (a, axis) in ["x", "y", "z"].into_iter().enumerate() {
            ui.label(axis);
            let step = 1.0 / dims[a] as f32;
            let (lo, hi) = (crop.min[a], crop.max[a]);
            let mut min = lo;
            let mut max = hi;
            ui.add(egui::DragValue::new(&mut min).range(0.0..=(hi - step).max(0.0)).speed(0.002).max_decimals(4))
                .accessible_name(format!("Crop {axis} min"));
            ui.add(egui::DragValue::new(&mut max).range((lo + step).min(1.0)..=1.0).speed(0.002).max_decimals(4))
                .accessible_name(format!("Crop {axis} max"));
            let (v0, v1) = ((min * dims[a] as f32).round() as u32, (max * dims[a] as f32).round() as u32);
            ui.label(RichText::new(format!("{v0}-{v1} of {}", dims[a])).weak());
            if min < max {
                crop.min[a] = min;
                crop.max[a] = max;
            }
            ui.end_row();
        }
    });
    if crop != cut.crop_box && Crop::problem(crop.min, crop.max).is_none() {
        cut.crop_box = crop;
        params.crop = crop;
    }
}

fn clip_rows(params: &mut RenderParams, cut: &mut CutUi, half: Vec3, ui: &mut egui::Ui) {
    ui.horizontal(|ui| {
        ui.label(format!("Clip planes ({}/{MAX_CLIP_PLANES})", cut.planes.len()));
        let add = ui
            .add_enabled(cut.planes.len() < MAX_CLIP_PLANES, egui::Button::new("Add plane"))
            .on_hover_text("Each plane keeps the side n . p <= offset (world units)");
        if add.clicked() {
            let plane = new_plane(&cut.planes, half, &params.crop);
            cut.planes.push(ClipEntry { plane, enabled: true });
            cut.apply_planes(params);
        }
    });
    let mut remove = None;
    let mut changed = false;
    let limit = half.length();
    for (i, entry) in cut.planes.iter_mut().enumerate() {
        ui.horizontal(|ui| {
            changed |=
                ui.checkbox(&mut entry.enabled, format!("Plane {}", i + 1)).on_hover_text("Off: kept in the list, not applied").changed();
            ui.label("n");
            for (a, axis) in ["x", "y", "z"].into_iter().enumerate() {
                let mut c = entry.plane.normal[a];
                if ui
                    .add(egui::DragValue::new(&mut c).range(-1.0..=1.0).speed(0.01).max_decimals(3))
                    .accessible_name(format!("Plane {} normal {axis}", i + 1))
                    .changed()
                {
                    let mut n = entry.plane.normal;
                    n[a] = c;
                    // A zero normal is no plane: keep the last one that was.
                    if n.as_dvec3().try_normalize().is_some() {
                        entry.plane.normal = n;
                        changed = true;
                    }
                }
            }
            ui.label("offset");
            changed |= ui
                .add(egui::DragValue::new(&mut entry.plane.offset).range(-limit..=limit).speed(0.005).max_decimals(3))
                .accessible_name(format!("Plane {} offset", i + 1))
                .changed();
        });
        ui.horizontal(|ui| {
            ui.add_space(24.0);
            if ui.small_button("Align to view").on_hover_text("Normal along the view direction, through the view's centre").clicked() {
                entry.plane = plane_facing_view(&params.camera);
                changed = true;
            }
            if ui.small_button("Flip").on_hover_text("Keep the other side").clicked() {
                entry.plane = ClipPlane { normal: -entry.plane.normal, offset: -entry.plane.offset };
                changed = true;
            }
            if ui.small_button("Remove").clicked() {
                remove = Some(i);
            }
        });
    }
    if let Some(i) = remove {
        cut.planes.remove(i);
        changed = true;
    }
    if changed {
        cut.apply_planes(params);
    }
}

/// The label volume's rows; what to open or clear is the returned action.
fn label_rows(params: &mut RenderParams, state: &mut LabelsState, labels: Option<&LabelVolume>, ui: &mut egui::Ui) -> Option<Action> {
    let mut action = None;
    ui.horizontal(|ui| {
        if ui.button("Open labels...").on_hover_text("A label volume of the same size (or type its path beside)").clicked() {
            match rfd::FileDialog::new().set_title("Open label volume").pick_file() {
                Some(path) => action = Some(Action::OpenLabels(path.display().to_string())),
                None => state.error = Some("No file chosen (or no desktop file dialog): type a path beside.".to_owned()),
            }
        }
        let field = ui.add(egui::TextEdit::singleline(&mut state.path_text).hint_text("label volume path").desired_width(140.0));
        let field = field.accessible_name("Label volume path");
        let enter = field.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
        if (ui.button("Load").clicked() || enter) && !state.path_text.trim().is_empty() {
            action = Some(Action::OpenLabels(state.path_text.trim().to_owned()));
        }
        if ui.add_enabled(labels.is_some(), egui::Button::new("Clear labels")).clicked() {
            action = Some(Action::ClearLabels);
        }
    });
    if let Some(spec) = state.loading() {
        ui.horizontal(|ui| {
            ui.spinner();
            ui.label(format!("Reading {spec}"));
        });
    }
    if let Some(error) = &state.error {
        ui.add(egui::Label::new(RichText::new(error).color(ui.visuals().error_fg_color)).wrap());
    }
    let Some(labels) = labels else {
        ui.label(RichText::new("No label volume").weak());
        return action;
    };
    let present: Vec<(u32, u64)> = labels.counts.iter().copied().filter(|&(l, _)| l >= 1).collect();
    let unlabelled = labels.counts.first().filter(|(l, _)| *l == 0).map_or(0, |&(_, n)| n);
    ui.add(egui::Label::new(format!("{}: {} labels, {} voxels without one", labels.source, present.len(), unlabelled)).truncate());
    let p = &mut params.labels;
    ui.horizontal(|ui| {
        ui.toggle_value(&mut p.only, "Only labels").on_hover_text("Hide what no label marks (label 0)");
        if ui.button("Show all").clicked() {
            p.hidden.clear();
            p.only = false;
        }
        if ui.button("Hide all").clicked() {
            p.hidden = present.iter().map(|&(l, _)| l).collect();
        }
        let label = ui.label("Mix");
        ui.add(egui::Slider::new(&mut p.mix, 0.0..=1.0).max_decimals(2))
            .labelled_by(label.id)
            .on_hover_text("How much of a labelled sample's colour is its label's");
    });
    egui::ScrollArea::vertical().id_salt("label table").max_height(LABEL_TABLE_HEIGHT).show(ui, |ui| {
        egui::Grid::new("label table grid").num_columns(6).striped(true).show(ui, |ui| {
            for h in ["", "", "label", "name", "voxels", "opacity"] {
                ui.label(RichText::new(h).weak());
            }
            ui.end_row();
            for &(l, count) in &present {
                let mut visible = !p.hidden.contains(&l);
                if ui.checkbox(&mut visible, "").accessible_name(format!("Show label {l}")).changed() {
                    set_label_visible(p, l, visible);
                }
                let mut rgb = label_color(p, l);
                if ui.color_edit_button_rgb(&mut rgb).accessible_name(format!("Label {l} colour")).changed() {
                    set_entry(&mut p.colors, l, rgb, &palette_color(l));
                }
                ui.label(l.to_string());
                let mut name = label_name(p, l).to_owned();
                let size = [90.0, ui.spacing().interact_size.y];
                if ui
                    .add_sized(size, egui::TextEdit::singleline(&mut name).hint_text("name"))
                    .accessible_name(format!("Label {l} name"))
                    .changed()
                {
                    let line: String = name.chars().filter(|c| *c != '\n' && *c != '\r').collect();
                    set_entry(&mut p.names, l, line, &String::new());
                }
                ui.label(count.to_string());
                let mut opacity = label_opacity(p, l);
                if ui
                    .add(egui::DragValue::new(&mut opacity).range(0.0..=1.0).speed(0.01).max_decimals(2))
                    .accessible_name(format!("Label {l} opacity"))
                    .changed()
                {
                    set_entry(&mut p.opacity, l, opacity, &1.0);
                }
                ui.end_row();
            }
        });
    });
    action
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn disabled_planes_stay_in_the_list_and_undo_is_followed() {
        let mut cut = CutUi::default();
        let mut p = RenderParams::default();
        let a = ClipPlane { normal: Vec3::X, offset: 0.1 };
        let b = ClipPlane { normal: Vec3::Y, offset: -0.2 };
        cut.planes = vec![ClipEntry { plane: a, enabled: true }, ClipEntry { plane: b, enabled: false }];
        cut.apply_planes(&mut p);
        assert_eq!(p.clip, vec![a]);
        cut.follow(&p);
        assert_eq!(cut.planes.len(), 2, "nothing to follow");
        // Undo back to both enabled.
        p.clip = vec![a, b];
        cut.follow(&p);
        assert_eq!(cut.planes, vec![ClipEntry { plane: a, enabled: true }, ClipEntry { plane: b, enabled: true }]);
        // A preset with no planes keeps the disabled ones only.
        cut.planes[1].enabled = false;
        p.clip.clear();
        cut.follow(&p);
        assert_eq!(cut.planes, vec![ClipEntry { plane: b, enabled: false }]);
    }

    #[test]
    fn the_crop_toggle_keeps_its_box() {
        let mut cut = CutUi::default();
        let mut p = RenderParams::default();
        let small = Crop { min: Vec3::splat(0.25), max: Vec3::splat(0.75) };
        p.crop = small;
        cut.follow(&p);
        assert!(cut.crop_enabled && cut.crop_box == small);
        cut.set_crop_enabled(&mut p, false);
        assert!(p.crop.is_whole());
        cut.follow(&p);
        assert_eq!(cut.crop_box, small, "kept while off");
        cut.set_crop_enabled(&mut p, true);
        assert_eq!(p.crop, small);
        // Undo back to no box (or a preset without one): the toggle goes off, the box stays for it.
        p.crop = Crop::default();
        cut.follow(&p);
        assert!(!cut.crop_enabled && cut.crop_box == small);
        // A box made whole by hand keeps the toggle on.
        cut.set_crop_enabled(&mut p, true);
        cut.crop_box = Crop::default();
        p.crop = Crop::default();
        cut.follow(&p);
        assert!(cut.crop_enabled);
    }

    #[test]
    fn label_entries_drop_defaults() {
        let mut l = Labels::default();
        set_entry(&mut l.opacity, 3, 0.5, &1.0);
        set_entry(&mut l.opacity, 1, 0.2, &1.0);
        assert_eq!(l.opacity, vec![(1, 0.2), (3, 0.5)]);
        set_entry(&mut l.opacity, 3, 1.0, &1.0);
        assert_eq!(l.opacity, vec![(1, 0.2)]);
        set_label_visible(&mut l, 4, false);
        set_label_visible(&mut l, 2, false);
        assert_eq!(l.hidden, vec![2, 4]);
        set_label_visible(&mut l, 4, true);
        assert_eq!(l.hidden, vec![2]);
        assert_eq!(label_color(&l, 1), palette_color(1));
    }

    #[test]
    fn align_to_view_faces_the_view_through_its_centre() {
        let camera = crate::params::Camera { yaw_deg: 0.0, pitch_deg: 0.0, target: Vec3::new(0.0, 0.0, 0.2), ..Default::default() };
        let plane = plane_facing_view(&camera);
        // The default camera looks down -z.
        assert!((plane.normal - Vec3::new(0.0, 0.0, -1.0)).length() < 1e-6, "{:?}", plane.normal);
        assert!((plane.offset + 0.2).abs() < 1e-6);
    }
}
