//! The volume and mip viewer: an axis-aligned slice of any mip level as RGB,
//! alpha or premultiplied colour, the table of levels with their dims and
//! memory, and the shadow mip level marked, so the choice of M is visible.

use egui::{Color32, RichText, TextureOptions};

use crate::volume::slices::{self, Axis, SliceChannel};

use super::CpuVolume;
use super::compare::CompareState;
use super::compare::VIEW_NAMES;
use crate::params::RenderParams;

/// Longest side of the slice image on screen, points.
const SLICE_VIEW_SIZE: f32 = 300.0;

#[derive(Clone)]
pub struct SliceViewerState {
    pub open: bool,
    pub axis: Axis,
    pub level: u32,
    /// Slice position as a fraction of the axis (0..1), so a level change keeps
    /// the same place in the volume.
    pub position: f64,
    pub channel: SliceChannel,
    texture: Option<(SliceKey, egui::TextureHandle)>,
}

impl Default for SliceViewerState {
    fn default() -> Self {
        Self { open: false, axis: Axis::Z, level: 0, position: 0.5, channel: SliceChannel::Rgb, texture: None }
    }
}

#[derive(Clone, Debug, PartialEq)]
struct SliceKey {
    generation: u64,
    axis: Axis,
    level: u32,
    index: u32,
    channel: SliceChannel,
    /// The TF a scalar slice was classified with.
    transfer: Option<(crate::params::Transfer, [u32; 2])>,
}

impl SliceViewerState {
    /// The slice index the position falls on in a level with `n` texels along the axis.
    pub fn index(&self, n: u32) -> u32 {
        ((self.position * n as f64).floor().max(0.0) as u32).min(n.saturating_sub(1))
    }

    /// The texture of the current slice of `volume`, made anew when the slice changes.
    fn texture(&mut self, ctx: &egui::Context, volume: &CpuVolume, transfer: &crate::params::Transfer) -> (egui::TextureHandle, [u32; 2]) {
        let level = volume.mips.level(&volume.volume, self.level);
        let index = self.index(level.dims[self.axis.index()]);
        let range = volume.volume.data_range().map(|r| transfer.effective_range(r));
        let scalar = range.map(|range| slices::ScalarView { transfer, range });
        let range_bits = range.map(|r| r.map(f32::to_bits));
        let size = slices::slice_size(level.dims, self.axis);
        // Compared in place (this runs every frame the window is open); the
        // TF is cloned into the key only when the slice is made anew.
        if let Some((k, handle)) = &self.texture
            && (k.generation, k.axis, k.level, k.index, k.channel) == (volume.generation, self.axis, self.level, index, self.channel)
            && k.transfer.as_ref().map(|(t, r)| (t, *r)) == range_bits.map(|r| (transfer, r))
        {
            return (handle.clone(), size);
        }
        let tf_key = range_bits.map(|r| (transfer.clone(), r));
        let key =
            SliceKey { generation: volume.generation, axis: self.axis, level: self.level, index, channel: self.channel, transfer: tf_key };
        let image = slices::slice_image(level, self.axis, index, self.channel, scalar);
        let colour = egui::ColorImage::from_rgba_unmultiplied([size[0] as usize, size[1] as usize], image.as_raw());
        let handle = ctx.load_texture("volume slice", colour, TextureOptions::NEAREST);
        self.texture = Some((key, handle.clone()));
        (handle, size)
    }
}

/// What the slice viewer reads besides its own state: the volume, the
/// parameters (TF, shadow mip) and the compare views' shadow mips.
pub struct SliceSources<'a> {
    pub volume: Option<&'a CpuVolume>,
    pub params: &'a RenderParams,
    pub compare: &'a CompareState,
}

/// The slice viewer window (shown while `state.open`).
pub fn window(state: &mut SliceViewerState, sources: SliceSources, ctx: &egui::Context) {
    let mut open = state.open;
    egui::Window::new("Volume slices")
        .open(&mut open)
        .default_pos(egui::pos2(360.0, 60.0))
        .resizable(false)
        .show(ctx, |ui| contents(state, &sources, ui));
    state.open = open;
}

fn contents(state: &mut SliceViewerState, sources: &SliceSources, ui: &mut egui::Ui) {
    let (params, compare) = (sources.params, sources.compare);
    let Some(volume) = sources.volume else {
        ui.label("No volume loaded");
        return;
    };
    let table = slices::level_table(&volume.volume, &volume.mips);
    let last = table.len() as u32 - 1;
    let levels = table.len() as u32;
    let shadow_mip = params.effective_shadow_mip(levels);
    // Which level each view's shadow rays read (compare views may differ).
    let view_mips: Vec<(&str, u32)> = if compare.enabled {
        (0..compare.layout.view_count())
            .map(|i| (VIEW_NAMES[i], compare.settings.view_params(params, i).effective_shadow_mip(levels)))
            .collect()
    } else {
        vec![("", shadow_mip)]
    };
    state.level = state.level.min(last);
    ui.horizontal(|ui| {
        ui.label("Axis");
        for axis in Axis::ALL {
            ui.radio_value(&mut state.axis, axis, axis.name());
        }
        ui.separator();
        let label = ui.label("Show");
        egui::ComboBox::from_id_salt("slice channel")
            .selected_text(state.channel.name())
            .show_ui(ui, |ui| {
                for channel in SliceChannel::ALL {
                    ui.selectable_value(&mut state.channel, channel, channel.name());
                }
            })
            .response
            .labelled_by(label.id);
    });
    ui.horizontal(|ui| {
        let label = ui.label("Level");
        ui.add(egui::Slider::new(&mut state.level, 0..=last)).labelled_by(label.id);
        if ui
            .add_enabled(state.level != shadow_mip, egui::Button::new(format!("Shadow mip {shadow_mip}")))
            .on_hover_text("Show the level stage 5's shadow rays read")
            .clicked()
        {
            state.level = shadow_mip;
        }
    });
    let dims = table[state.level as usize].dims;
    let n = dims[state.axis.index()];
    let mut index = state.index(n);
    ui.horizontal(|ui| {
        let label = ui.label(format!("Slice {}", state.axis.name()));
        if ui.add(egui::Slider::new(&mut index, 0..=n - 1)).labelled_by(label.id).changed() {
            state.position = (index as f64 + 0.5) / n as f64;
        }
    });
    let (texture, [w, h]) = state.texture(ui.ctx(), volume, &params.transfer);
    let scale = SLICE_VIEW_SIZE / w.max(h) as f32;
    let response =
        ui.add(egui::Image::new(&texture).fit_to_exact_size(egui::vec2(w as f32 * scale, h as f32 * scale)).sense(egui::Sense::hover()));
    let caption = format!(
        "level {} ({} x {} x {}), {} = {index}: {}",
        state.level,
        dims[0],
        dims[1],
        dims[2],
        state.axis.name(),
        state.axis.plane_caption()
    );
    ui.label(RichText::new(caption).small());
    if let Some(pos) = response.hover_pos() {
        let col = (((pos.x - response.rect.min.x) / scale) as u32).min(w - 1);
        let row = (((pos.y - response.rect.min.y) / scale) as u32).min(h - 1);
        let [x, y, z] = slices::texel_at(dims, state.axis, index, col, row);
        let level = volume.mips.level(&volume.volume, state.level);
        let text = match level.texels {
            crate::volume::mips::Texels::Rgba8(_) => {
                let v = level.get(x, y, z);
                format!("texel ({x}, {y}, {z})\nRGBA {} {} {} {}", v[0], v[1], v[2], v[3])
            }
            crate::volume::mips::Texels::Scalar(_) => {
                let v = level.value(x, y, z);
                let range = params.transfer.effective_range(volume.volume.data_range().unwrap_or([0.0, 1.0]));
                let x_tf = crate::params::Transfer::position(range, v);
                format!("texel ({x}, {y}, {z})\nvalue {v}\nTF x {x_tf:.4}, A {:.4}", params.transfer.alpha_at(x_tf))
            }
        };
        response.on_hover_text_at_pointer(text);
    }
    ui.separator();
    level_grid(ui, &table, state.level, &view_mips);
}

/// The level table; `view_mips` names the shadow mip level of each view
/// (one unnamed entry outside compare mode).
fn level_grid(ui: &mut egui::Ui, table: &[slices::LevelInfo], shown: u32, view_mips: &[(&str, u32)]) {
    egui::Grid::new("mip levels").num_columns(4).striped(true).show(ui, |ui| {
        for heading in ["Level", "Dims", "Memory", "Voxels per texel"] {
            ui.label(RichText::new(heading).strong());
        }
        ui.end_row();
        let total: usize = table.iter().map(|l| l.bytes).sum();
        for info in table {
            let mut name = info.level.to_string();
            let views: Vec<&str> = view_mips.iter().filter(|(_, m)| *m == info.level).map(|(v, _)| *v).collect();
            if !views.is_empty() {
                name.push_str(&format!(" (shadow mip{}{})", if views[0].is_empty() { "" } else { " " }, views.join(" ")));
            }
            let text =
                |s: String| if info.level == shown { RichText::new(s).color(Color32::from_rgb(120, 190, 255)) } else { RichText::new(s) };
            ui.label(text(name));
            ui.label(text(format!("{} x {} x {}", info.dims[0], info.dims[1], info.dims[2])));
            ui.label(text(format_bytes(info.bytes)));
            ui.label(text(format!("{0}^3", info.voxels_per_texel)));
            ui.end_row();
        }
        ui.label("All");
        ui.label("");
        ui.label(format_bytes(total));
        ui.end_row();
    });
}

/// "64.0 MiB", "32.0 KiB", "4 B".
pub fn format_bytes(bytes: usize) -> String {
    match bytes {
        b if b >= 1 << 20 => format!("{:.1} MiB", b as f64 / (1u64 << 20) as f64),
        b if b >= 1 << 10 => format!("{:.1} KiB", b as f64 / 1024.0),
        b => format!("{b} B"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bytes_read_naturally() {
        assert_eq!(format_bytes(64 << 20), "64.0 MiB");
        assert_eq!(format_bytes(32 * 1024), "32.0 KiB");
        assert_eq!(format_bytes(4), "4 B");
    }

    #[test]
    fn position_maps_to_the_same_place_on_every_level() {
        let state = SliceViewerState { position: (40.0 + 0.5) / 256.0, ..Default::default() };
        assert_eq!(state.index(256), 40);
        assert_eq!(state.index(128), 20);
        assert_eq!(state.index(16), 2);
        assert_eq!(state.index(1), 0);
        let end = SliceViewerState { position: 1.0, ..Default::default() };
        assert_eq!(end.index(64), 63);
    }
}
