//! The linked slice views ("3D + slices"): beside the 3D view, the axial,
//! coronal and sagittal slices (the volume's z, y and x axes; the patient's
//! planes, with the patient direction at each image edge, when the file
//! gives its orientation, see [`layout::view_labels`]) through a
//! shared [`Crosshair`], each with the voxel spacing's aspect, as windowed
//! grey or through the TF (or a mip level's RGB, alpha, premultiplied
//! colour), nearest or linear, with the label volume's colours, the crop
//! box and the inspector's ray drawn over it. A click or drag in a slice
//! moves the crosshair (the other two slices follow), the wheel, Page
//! Up/Down or the Up/Down arrows step through the slice under the pointer,
//! Left/Right move the crosshair one texel across it. With a (non-oblique)
//! orientation the slices are drawn as radiologists read them
//! ([`layout::ViewMapping`]). Any mip level can be
//! shown, with the table of levels and the shadow mip marked, so the
//! choice of M is visible.
//!
//! Slices are cut on the UI thread: a slice is at most
//! [`MAX_SLICE_TEXELS`] texels (a coarser level is shown past that); a
//! 512 x 512 one takes 7 ms as grey, 18 ms through the TF in a debug build.
//! Each view's texture is kept until its volume, level, index or look changes.
//!
//! The slice views' geometry is [`layout`], the shared crosshair [`crosshair`].

pub mod crosshair;
pub mod layout;

use egui::{Color32, Rect, RichText, Stroke, TextureOptions};
use glam::DVec3;
use image::RgbaImage;

use crate::cut::labels::{LabelTable, LabelVolume};
use crate::params::{RenderParams, Transfer};
use crate::volume::mips::LevelRef;
use crate::volume::slices::{self, Axis, SliceChannel};

use crate::app::CpuVolume;
use crate::app::compare::{CompareState, VIEW_NAMES};
use crate::app::slices::crosshair::{Crosshair, axis_colour, readout};
use crate::app::slices::layout::{
    EdgeLetters, ViewLabels, ViewMapping, fit, plane_extent, screen_of, uv_in, view_axes, view_labels, view_name,
};

/// The largest slice cut on the UI thread (a 1024^2 slice); a finer level's
/// slices are shown from the first level under it.
pub const MAX_SLICE_TEXELS: u64 = 1024 * 1024;
/// How much of a labelled pixel's colour is its label's.
const LABEL_OVERLAY_MIX: f32 = 0.45;
/// The crop box's outline, as in the 3D view.
const CROP_COLOUR: Color32 = Color32::from_rgb(255, 200, 60);
const RAY_COLOUR: Color32 = Color32::from_rgb(120, 220, 255);
/// Wheel travel (points) that steps one slice.
const POINTS_PER_SLICE: f32 = 40.0;

/// How a slice's texels are magnified on screen.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SliceFilter {
    Nearest,
    Linear,
}

impl SliceFilter {
    fn options(self) -> TextureOptions {
        match self {
            SliceFilter::Nearest => TextureOptions::NEAREST,
            SliceFilter::Linear => TextureOptions::LINEAR,
        }
    }
}

pub struct SliceViewerState {
    /// The layout shows the slice views beside the 3D view.
    pub open: bool,
    /// The mip level asked for (a coarser one is shown for huge slices).
    pub level: u32,
    /// What a slice shows; `None`: windowed grey for scalar data, RGB for RGBA.
    pub channel: Option<SliceChannel>,
    pub filter: SliceFilter,
    /// The shared voxel; `None` until a volume is shown (then its centre).
    pub crosshair: Option<Crosshair>,
    /// Each view's texture, by [`Axis::index`].
    textures: [Option<SliceTexture>; 3],
    /// Where each view's image was drawn last frame.
    image_rects: [Option<Rect>; 3],
    /// Each view's title, caption and edge letters last frame.
    labels: [Option<ViewLabels>; 3],
    /// Wheel travel not yet a whole slice.
    wheel: f32,
}

impl Default for SliceViewerState {
    fn default() -> Self {
        Self {
            open: false,
            level: 0,
            channel: None,
            filter: SliceFilter::Nearest,
            crosshair: None,
            textures: Default::default(),
            image_rects: [None; 3],
            labels: Default::default(),
            wheel: 0.0,
        }
    }
}

/// Everything a slice texture was made from.
#[derive(Clone, Debug, PartialEq)]
struct SliceKey {
    generation: u64,
    axis: Axis,
    level: u32,
    index: u32,
    channel: SliceChannel,
    filter: SliceFilter,
    /// The TF and its range a scalar slice was classified with.
    transfer: Option<(Transfer, [u32; 2])>,
    /// The label volume (by address) and the label keys its colours came from.
    labels: Option<(usize, crate::cut::Labels)>,
}

struct SliceTexture {
    key: SliceKey,
    handle: egui::TextureHandle,
    /// The pixels uploaded (kept for tests; a few hundred KiB at most).
    pixels: RgbaImage,
}

/// What a view shows now (for tests).
pub struct ShownSlice<'a> {
    pub level: u32,
    pub index: u32,
    /// The texture's pixels.
    pub pixels: &'a RgbaImage,
    /// Where the image was drawn (points).
    pub rect: Option<Rect>,
    /// Its title, caption and edge letters (patient directions when the volume has an orientation).
    pub labels: Option<&'a ViewLabels>,
}

impl SliceViewerState {
    /// The slice the `axis` view shows now, once drawn.
    pub fn shown(&self, axis: Axis) -> Option<ShownSlice<'_>> {
        let t = self.textures[axis.index()].as_ref()?;
        let (rect, labels) = (self.image_rects[axis.index()], self.labels[axis.index()].as_ref());
        Some(ShownSlice { level: t.key.level, index: t.key.index, pixels: &t.pixels, rect, labels })
    }

    /// The channel shown for a volume that is scalar or not.
    pub fn shown_channel(&self, scalar: bool) -> SliceChannel {
        self.channel.unwrap_or(if scalar { SliceChannel::Windowed } else { SliceChannel::Rgb })
    }

    /// The level shown: the one asked for, or the first coarser one whose
    /// largest slice is at most [`MAX_SLICE_TEXELS`].
    fn shown_level(&self, volume: &CpuVolume) -> u32 {
        let last = volume.mips.level_count() - 1;
        let mut level = self.level.min(last);
        while level < last && largest_slice_texels(volume.mips.level(&volume.volume, level).dims) > MAX_SLICE_TEXELS {
            level += 1;
        }
        level
    }

    /// The crosshair for `dims`: the one there is, kept inside, or the centre.
    fn crosshair_for(&mut self, dims: [u32; 3]) -> Crosshair {
        let crosshair = self.crosshair.map_or_else(|| Crosshair::centre(dims), |c| c.clamped(dims));
        self.crosshair = Some(crosshair);
        crosshair
    }

    /// The texture of the `axis` view's slice, made anew when what it shows changed.
    fn texture(&mut self, ctx: &egui::Context, volume: &CpuVolume, axis: Axis, look: &SliceLook) -> egui::TextureHandle {
        let level = volume.mips.level(&volume.volume, look.level);
        let crosshair = self.crosshair_for(volume.volume.dims);
        let index = crosshair.index_on_level(axis, volume.volume.dims, level.dims);
        let range = volume.volume.data_range().map(|r| look.transfer.effective_range(r));
        let labels = volume.volume.labels.as_ref().map(|l| (std::sync::Arc::as_ptr(l) as usize, look.labels.clone()));
        let key = SliceKey {
            generation: volume.generation,
            axis,
            level: look.level,
            index,
            channel: look.channel,
            filter: self.filter,
            transfer: range.map(|r| (look.transfer.clone(), r.map(f32::to_bits))),
            labels,
        };
        let slot = &mut self.textures[axis.index()];
        if let Some(t) = slot.as_ref().filter(|t| t.key == key) {
            return t.handle.clone();
        }
        let scalar = range.map(|range| slices::ScalarView { transfer: look.transfer, range });
        let mut pixels = slices::slice_image(level, axis, index, look.channel, scalar);
        if let Some(label_volume) = &volume.volume.labels {
            let table = LabelTable::new(look.labels, label_volume.max_label());
            paint_labels(&mut pixels, level, axis, index, label_volume, &table);
        }
        // Cut in the volume's layout, drawn in the view's (radiological with an orientation).
        let pixels = ViewMapping::of(axis, volume.volume.orientation.as_ref()).arrange(pixels, level.dims);
        let colour = egui::ColorImage::from_rgba_unmultiplied([pixels.width() as usize, pixels.height() as usize], pixels.as_raw());
        let handle = ctx.load_texture(format!("{} slice", view_name(axis)), colour, self.filter.options());
        *slot = Some(SliceTexture { key, handle: handle.clone(), pixels });
        handle
    }
}

/// Texels of the largest axis-aligned slice of a level with `dims`.
fn largest_slice_texels(dims: [u32; 3]) -> u64 {
    let mut d = dims.map(u64::from);
    d.sort_unstable();
    d[1] * d[2]
}

/// How every view's slice looks this frame.
struct SliceLook<'a> {
    level: u32,
    channel: SliceChannel,
    transfer: &'a Transfer,
    labels: &'a crate::cut::Labels,
}

/// Mixes each labelled texel's label colour into `pixels` (slice `index`
/// along `axis` of `level`); label 0 and hidden labels are left as they are.
pub fn paint_labels(pixels: &mut RgbaImage, level: LevelRef<'_>, axis: Axis, index: u32, labels: &LabelVolume, table: &LabelTable) {
    let dims = level.dims;
    for (col, row, px) in pixels.enumerate_pixels_mut() {
        let texel = slices::texel_at(dims, axis, index, col, row);
        let uvw = DVec3::from_array(std::array::from_fn(|a| (texel[a] as f64 + 0.5) / dims[a] as f64));
        let label = labels.at(uvw);
        if label == 0 || table.factor(label) <= 0.0 {
            continue;
        }
        let colour = table.color.get(label as usize).copied().unwrap_or([1.0; 3]);
        for (byte, label_colour) in px.0.iter_mut().zip(colour) {
            let mixed = (1.0 - LABEL_OVERLAY_MIX) * *byte as f32 + LABEL_OVERLAY_MIX * label_colour.clamp(0.0, 1.0) * 255.0;
            *byte = mixed.round() as u8;
        }
    }
}

/// What the slice views read besides their own state.
pub struct SliceSources<'a> {
    pub volume: Option<&'a CpuVolume>,
    pub params: &'a RenderParams,
    pub compare: &'a CompareState,
    /// The crop box applies (its outline is drawn).
    pub crop_enabled: bool,
    /// The inspector's pinned ray inside the box: entry and exit (world).
    pub inspector_ray: Option<(DVec3, DVec3)>,
}

/// The slice views: the controls, the crosshair's readout, then the three
/// slices filling the rest of `ui` from top to bottom.
pub fn panel(state: &mut SliceViewerState, sources: &SliceSources, ui: &mut egui::Ui) {
    let Some(volume) = sources.volume else {
        ui.label("No volume loaded");
        return;
    };
    let scalar = volume.volume.is_scalar();
    controls(state, sources, volume, ui);
    let look = SliceLook {
        level: state.shown_level(volume),
        channel: state.shown_channel(scalar),
        transfer: &sources.params.transfer,
        labels: &sources.params.labels,
    };
    let crosshair = state.crosshair_for(volume.volume.dims);
    ui.label(RichText::new(readout(&volume.volume, &sources.params.labels, crosshair)).monospace().small());
    // Each pane is its caption row and its image, with spacing after each.
    let overhead = ui.spacing().interact_size.y + 3.0 * ui.spacing().item_spacing.y;
    let axes = view_axes(volume.volume.orientation.as_ref());
    for (k, axis) in axes.into_iter().enumerate() {
        let panes_left = (axes.len() - k) as f32;
        let pane_height = (ui.available_height() / panes_left - overhead).max(48.0);
        slice_pane(state, sources, volume, axis, &look, pane_height, ui);
    }
}

fn controls(state: &mut SliceViewerState, sources: &SliceSources, volume: &CpuVolume, ui: &mut egui::Ui) {
    let scalar = volume.volume.is_scalar();
    ui.horizontal_wrapped(|ui| {
        let label = ui.label("Show");
        let shown = state.shown_channel(scalar);
        egui::ComboBox::from_id_salt("slice channel")
            .selected_text(channel_name(shown, scalar))
            .show_ui(ui, |ui| {
                for channel in SliceChannel::ALL {
                    if ui.selectable_label(shown == channel, channel_name(channel, scalar)).clicked() {
                        state.channel = Some(channel);
                    }
                }
            })
            .response
            .labelled_by(label.id);
        ui.radio_value(&mut state.filter, SliceFilter::Nearest, "nearest");
        ui.radio_value(&mut state.filter, SliceFilter::Linear, "linear");
    });
    let table = slices::level_table(&volume.volume, &volume.mips);
    let last = table.len() as u32 - 1;
    let shadow_mip = sources.params.effective_shadow_mip(table.len() as u32);
    state.level = state.level.min(last);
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
    egui::CollapsingHeader::new("Mip levels").id_salt("slice mip levels").show(ui, |ui| {
        level_grid(ui, &table, state.shown_level(volume), &view_mips(sources, table.len() as u32));
    });
}

/// The names of what a slice shows; a scalar slice's RGB is the TF's colour.
fn channel_name(channel: SliceChannel, scalar: bool) -> &'static str {
    match channel {
        SliceChannel::Rgb if scalar => "through the TF",
        SliceChannel::Windowed if scalar => "windowed grey",
        other => other.name(),
    }
}

/// Which level each view's shadow rays read (compare views may differ).
fn view_mips(sources: &SliceSources, levels: u32) -> Vec<(&'static str, u32)> {
    let (params, compare) = (sources.params, sources.compare);
    if compare.enabled {
        (0..compare.layout.view_count())
            .map(|i| (VIEW_NAMES[i], compare.settings.view_params(params, i).effective_shadow_mip(levels)))
            .collect()
    } else {
        vec![("", params.effective_shadow_mip(levels))]
    }
}

/// One slice view: its caption, its image in `height` points with the
/// overlays, and the crosshair's input.
fn slice_pane(
    state: &mut SliceViewerState,
    sources: &SliceSources,
    volume: &CpuVolume,
    axis: Axis,
    look: &SliceLook,
    height: f32,
    ui: &mut egui::Ui,
) {
    let dims = volume.volume.dims;
    let level_dims = volume.mips.level(&volume.volume, look.level).dims;
    let texture = state.texture(ui.ctx(), volume, axis, look);
    let crosshair = state.crosshair_for(dims);
    let index = crosshair.index_on_level(axis, dims, level_dims);
    let n = level_dims[axis.index()];
    let level_note = if look.level == 0 { String::new() } else { format!(" (level {})", look.level) };
    let mapping = ViewMapping::of(axis, volume.volume.orientation.as_ref());
    let labels = view_labels(axis, volume.volume.orientation.as_ref(), index, n - 1, &level_note);
    ui.horizontal(|ui| {
        let (swatch, _) = ui.allocate_exact_size(egui::vec2(10.0, 10.0), egui::Sense::hover());
        ui.painter().rect_filled(swatch, 2.0, axis_colour(axis));
        ui.label(&labels.caption).on_hover_text(&labels.hover);
    });
    let (area, _) = ui.allocate_exact_size(egui::vec2(ui.available_width(), height), egui::Sense::hover());
    let image = fit(area, plane_extent(dims, volume.volume.spacing, &mapping));
    state.image_rects[axis.index()] = Some(image);
    let response = ui.interact(image, ui.scope_id().with(("slice view", axis.index())), egui::Sense::click_and_drag());
    let painter = ui.painter().with_clip_rect(area);
    painter.rect_filled(area, 0.0, Color32::from_gray(12));
    let full_uv = Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0));
    painter.image(texture.id(), image, full_uv, Color32::WHITE);
    painter.rect_stroke(image, 0.0, Stroke::new(1.0, axis_colour(axis).gamma_multiply(0.7)), egui::StrokeKind::Outside);
    let at = crosshair.texcoord(dims);
    if sources.crop_enabled {
        draw_crop(&painter, image, &mapping, &sources.params.crop, at[axis.index()]);
    }
    if let Some((entry, exit)) = sources.inspector_ray {
        draw_ray(&painter, image, &mapping, volume, (entry, exit), at[axis.index()]);
    }
    draw_crosshair_lines(&painter, image, &mapping, at);
    if let Some(letters) = labels.letters {
        draw_edge_letters(&painter, image, screen_of(image, &mapping, at), letters);
    }
    state.labels[axis.index()] = Some(labels);
    // A press or drag moves the crosshair in this plane; the wheel, Page
    // Up/Down and the Up/Down arrows step through the slices under the
    // pointer, Left/Right move the crosshair a texel across the image.
    if (response.is_pointer_button_down_on() || response.clicked())
        && let Some(pos) = response.interact_pointer_pos()
    {
        let mut moved = crosshair;
        moved.set_in_plane(&mapping, dims, uv_in(image, pos));
        state.crosshair = Some(moved);
    }
    // The pointer's place, not `hovered()`: a frame that gathered a click
    // elsewhere, a move and wheel events (a slow frame) still steps.
    if ui.rect_contains_pointer(image) {
        let keys = SliceKeys::of(ui);
        let steps = state.wheel_steps(ui) + keys.slices;
        // One texel of the level shown along voxel axis `a`.
        let texel = |a: usize| (dims[a] / level_dims[a]).max(1) as i64;
        let mut moved = state.crosshair_for(dims);
        moved.step(axis, steps * texel(axis.index()), dims);
        let (right, sign) = mapping.right();
        moved.step(Axis::ALL[right], keys.sideways * sign * texel(right), dims);
        state.crosshair = Some(moved);
    }
}

impl SliceViewerState {
    /// Whether the pointer is over one of the slice images (where they were
    /// drawn last frame): the arrow keys are the slice view's there.
    pub fn pointer_over_slice(&self, ctx: &egui::Context) -> bool {
        self.open && ctx.pointer_hover_pos().is_some_and(|p| self.image_rects.iter().flatten().any(|r| r.contains(p)))
    }

    /// Whole slices of this frame's wheel events (over the slice), keeping the rest.
    fn wheel_steps(&mut self, ui: &egui::Ui) -> i64 {
        let points: f32 = ui.input(|i| {
            i.events
                .iter()
                .filter_map(|e| match e {
                    egui::Event::MouseWheel { unit: egui::MouseWheelUnit::Point, delta, .. } => Some(delta.y),
                    egui::Event::MouseWheel { unit: egui::MouseWheelUnit::Line, delta, .. } => Some(delta.y * POINTS_PER_SLICE),
                    egui::Event::MouseWheel { unit: egui::MouseWheelUnit::Page, delta, .. } => Some(delta.y * 10.0 * POINTS_PER_SLICE),
                    _ => None,
                })
                .sum()
        });
        self.wheel += points / POINTS_PER_SLICE;
        let steps = self.wheel.trunc();
        self.wheel -= steps;
        steps as i64
    }
}

/// The keys a slice view takes while the pointer is over it (the 3D
/// view's arrow keys give way there, see `app::input::keyboard`).
#[derive(Default)]
struct SliceKeys {
    /// Page Up or Up: +1 slice each press (repeats count); Page Down or Down: -1.
    slices: i64,
    /// Right: +1 texel towards the image's right edge; Left: -1.
    sideways: i64,
}

impl SliceKeys {
    /// This frame's presses; none while a text field has the keyboard.
    fn of(ui: &egui::Ui) -> Self {
        if ui.ctx().egui_wants_keyboard_input() {
            return Self::default();
        }
        ui.input(|i| {
            let mut keys = Self::default();
            for e in &i.events {
                let egui::Event::Key { key, pressed: true, .. } = e else { continue };
                match key {
                    egui::Key::PageUp | egui::Key::ArrowUp => keys.slices += 1,
                    egui::Key::PageDown | egui::Key::ArrowDown => keys.slices -= 1,
                    egui::Key::ArrowRight => keys.sideways += 1,
                    egui::Key::ArrowLeft => keys.sideways -= 1,
                    _ => {}
                }
            }
            keys
        })
    }
}

/// The patient directions at the middle of each edge of `image`, on a dark
/// plate so they read over any slice: kept inside the part of the image the
/// painter shows, and moved beside the crosshair's lines (through `cross`)
/// rather than on them ([`letter_rect`]).
fn draw_edge_letters(painter: &egui::Painter, image: Rect, cross: egui::Pos2, letters: EdgeLetters) {
    let visible = image.intersect(painter.clip_rect());
    if !visible.is_positive() {
        return;
    }
    let font = egui::FontId::proportional(13.0);
    for (letter, edge) in
        [(letters.left, Edge::Left), (letters.right, Edge::Right), (letters.top, Edge::Top), (letters.bottom, Edge::Bottom)]
    {
        let galley = painter.layout_no_wrap(letter.to_string(), font.clone(), Color32::from_rgb(255, 235, 150));
        let rect = letter_rect(edge, galley.size() + 2.0 * LETTER_PAD, visible, cross);
        painter.rect_filled(rect, 3.0, Color32::from_black_alpha(170));
        painter.galley(rect.min + LETTER_PAD, galley, Color32::from_rgb(255, 235, 150));
    }
}

/// The room around an edge letter inside its plate.
const LETTER_PAD: egui::Vec2 = egui::vec2(2.0, 0.0);

/// An edge of a slice image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Edge {
    Left,
    Right,
    Top,
    Bottom,
}

/// Where an edge letter's plate of `size` goes: at the middle of `edge` of
/// `visible` (the image as far as it is shown), 2 points in; when that
/// covers the crosshair's line across the edge (the vertical line through
/// `cross` for the top and bottom letters, the horizontal one for the left
/// and right), beside the line with a 3-point gap, on the side with room
/// (after the line first). Always inside `visible` when it fits.
fn letter_rect(edge: Edge, size: egui::Vec2, visible: Rect, cross: egui::Pos2) -> Rect {
    let (inset, gap) = (2.0, 3.0);
    let c = visible.center();
    let mut rect = match edge {
        Edge::Left => Rect::from_min_size(egui::pos2(visible.min.x + inset, c.y - 0.5 * size.y), size),
        Edge::Right => Rect::from_min_size(egui::pos2(visible.max.x - inset - size.x, c.y - 0.5 * size.y), size),
        Edge::Top => Rect::from_min_size(egui::pos2(c.x - 0.5 * size.x, visible.min.y + inset), size),
        Edge::Bottom => Rect::from_min_size(egui::pos2(c.x - 0.5 * size.x, visible.max.y - inset - size.y), size),
    };
    // The line the letter would sit on, and which way along the edge it moves.
    let (line, along) = match edge {
        Edge::Top | Edge::Bottom => (cross.x, egui::Vec2::X),
        Edge::Left | Edge::Right => (cross.y, egui::Vec2::Y),
    };
    let span = |r: Rect| if along.x > 0.0 { r.x_range() } else { r.y_range() };
    let (lo, hi) = (span(visible).min, span(visible).max);
    let extent = span(rect).span();
    if span(rect).expand(gap).contains(line) {
        let start = if line + gap + extent <= hi - inset || line - gap - extent < lo + inset { line + gap } else { line - gap - extent };
        rect = rect.translate(along * (start - span(rect).min));
    }
    // Inside what is shown, as far as it fits.
    let shift = egui::vec2(
        (visible.min.x - rect.min.x).max(0.0) - (rect.max.x - visible.max.x).max(0.0),
        (visible.min.y - rect.min.y).max(0.0) - (rect.max.y - visible.max.y).max(0.0),
    );
    rect.translate(shift)
}

/// The two lines through the crosshair, each in the colour of the slice
/// view whose plane it is, with a gap at the voxel.
fn draw_crosshair_lines(painter: &egui::Painter, image: Rect, mapping: &ViewMapping, at: DVec3) {
    let (col, row) = (mapping.across, mapping.down);
    let c = screen_of(image, mapping, at);
    let gap = 4.0;
    let shadow = Stroke::new(3.0, Color32::from_black_alpha(140));
    let vertical = Stroke::new(1.0, axis_colour(Axis::ALL[col]));
    let horizontal = Stroke::new(1.0, axis_colour(Axis::ALL[row]));
    for (stroke_of, from, to) in [
        (vertical, egui::pos2(c.x, image.min.y), egui::pos2(c.x, c.y - gap)),
        (vertical, egui::pos2(c.x, c.y + gap), egui::pos2(c.x, image.max.y)),
        (horizontal, egui::pos2(image.min.x, c.y), egui::pos2(c.x - gap, c.y)),
        (horizontal, egui::pos2(c.x + gap, c.y), egui::pos2(image.max.x, c.y)),
    ] {
        painter.line_segment([from, to], shadow);
        painter.line_segment([from, to], stroke_of);
    }
}

/// The crop box's outline in the slice: solid where the slice (at texture
/// coordinate `depth` along `axis`) cuts the box, faint where it misses it.
fn draw_crop(painter: &egui::Painter, image: Rect, mapping: &ViewMapping, crop: &crate::cut::Crop, depth: f64) {
    let (lo, hi) = (crop.min.as_dvec3(), crop.max.as_dvec3());
    let rect = Rect::from_two_pos(screen_of(image, mapping, lo), screen_of(image, mapping, hi));
    let a = mapping.axis.index();
    let inside = (lo[a]..=hi[a]).contains(&depth);
    let colour = if inside { CROP_COLOUR } else { CROP_COLOUR.gamma_multiply(0.35) };
    painter.rect_stroke(rect, 0.0, Stroke::new(1.5, colour), egui::StrokeKind::Middle);
}

/// The inspector's ray projected into the slice, with a dot where it
/// crosses the slice's plane.
fn draw_ray(painter: &egui::Painter, image: Rect, mapping: &ViewMapping, volume: &CpuVolume, (entry, exit): (DVec3, DVec3), depth: f64) {
    let (lo, hi) = crate::app::cut::world_box(volume.volume.box_half_extent());
    let texcoord = |p: DVec3| (p - lo) / (hi - lo);
    let (p, q) = (texcoord(entry), texcoord(exit));
    let (sp, sq) = (screen_of(image, mapping, p), screen_of(image, mapping, q));
    painter.line_segment([sp, sq], Stroke::new(3.0, Color32::from_black_alpha(140)));
    painter.line_segment([sp, sq], Stroke::new(1.5, RAY_COLOUR));
    let a = mapping.axis.index();
    let along = q[a] - p[a];
    if along.abs() > 1e-12 {
        let t = (depth - p[a]) / along;
        if (0.0..=1.0).contains(&t) {
            painter.circle_filled(screen_of(image, mapping, p + (q - p) * t), 3.0, RAY_COLOUR);
        }
    }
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
    fn edge_letters_stay_inside_what_is_shown_and_off_the_crosshair() {
        let image = Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(200.0, 100.0));
        let size = egui::vec2(12.0, 16.0);
        let centre = image.center();
        for edge in [Edge::Left, Edge::Right, Edge::Top, Edge::Bottom] {
            // Crosshair at the middle, where every letter would sit on a line.
            let r = letter_rect(edge, size, image, centre);
            assert!(image.contains_rect(r), "{edge:?}: {r:?}");
            let line_free = match edge {
                Edge::Top | Edge::Bottom => !r.x_range().contains(centre.x),
                Edge::Left | Edge::Right => !r.y_range().contains(centre.y),
            };
            assert!(line_free, "{edge:?} on the crosshair: {r:?}");
            // Crosshair away from the middle: the letter stays at the middle of its edge.
            let away = letter_rect(edge, size, image, egui::pos2(20.0, 10.0));
            let mid = match edge {
                Edge::Top | Edge::Bottom => (away.center().x - centre.x).abs(),
                Edge::Left | Edge::Right => (away.center().y - centre.y).abs(),
            };
            assert!(mid < 1e-3, "{edge:?} moved without a line: {away:?}");
        }
        // A line near the right end: the top letter goes to its left, inside the image.
        let r = letter_rect(Edge::Top, size, Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(20.0, 100.0)), egui::pos2(14.0, 50.0));
        assert!(r.min.x >= 0.0 && r.max.x <= 20.0, "{r:?}");
        // An image cut at the bottom (under another panel): the bottom letter sits above the cut.
        let shown = Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(200.0, 70.0));
        let r = letter_rect(Edge::Bottom, size, shown, egui::pos2(30.0, 30.0));
        assert!(shown.contains_rect(r), "{r:?}");
    }

    #[test]
    fn bytes_read_naturally() {
        assert_eq!(format_bytes(64 << 20), "64.0 MiB");
        assert_eq!(format_bytes(32 * 1024), "32.0 KiB");
        assert_eq!(format_bytes(4), "4 B");
    }

    #[test]
    fn the_largest_slice_is_of_the_two_longest_axes() {
        assert_eq!(largest_slice_texels([512, 512, 100]), 512 * 512);
        assert_eq!(largest_slice_texels([10, 2048, 1024]), 2048 * 1024);
    }

    #[test]
    fn labels_tint_only_labelled_visible_texels() {
        let volume = crate::volume::Volume::scalar([2, 1, 1], vec![0.0, 1.0], "two");
        let labels = crate::volume::Volume::scalar([2, 1, 1], vec![0.0, 2.0], "labels");
        let label_volume = LabelVolume::new(&labels, &volume).unwrap();
        let level = crate::volume::mips::level0(&volume);
        let grey = || RgbaImage::from_pixel(2, 1, image::Rgba([100, 100, 100, 255]));
        let mut pixels = grey();
        let table = LabelTable::new(&crate::cut::Labels::default(), label_volume.max_label());
        paint_labels(&mut pixels, level, Axis::Z, 0, &label_volume, &table);
        assert_eq!(pixels.get_pixel(0, 0).0, [100, 100, 100, 255], "label 0 is left alone");
        assert_ne!(pixels.get_pixel(1, 0).0, [100, 100, 100, 255], "label 2 is tinted");
        let hidden = LabelTable::new(&crate::cut::Labels { hidden: vec![2], ..Default::default() }, 2);
        let mut untouched = grey();
        paint_labels(&mut untouched, level, Axis::Z, 0, &label_volume, &hidden);
        assert_eq!(untouched, grey(), "a hidden label is not drawn");
    }
}
