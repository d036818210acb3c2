//! The preset gallery (issue 25): every shipped and user preset that fits the
//! current volume ([`fit`]) as a small thumbnail of that volume, rendered on
//! the thumbnail thread ([`worker`]) and cached by volume and preset file;
//! one click applies the preset to the volume shown, as one undo step.
//!
//! The window draws from the [`GalleryState`] and the presets it is lent;
//! the card clicked is the [`Action::ApplyPreset`] it returns.

mod fit;
pub mod worker;

use std::collections::hash_map::Entry;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use egui::RichText;
use image::RgbaImage;

use crate::render::context::GpuContext;

use crate::app::CpuVolume;
use crate::app::action::Action;
use crate::app::presets::{PresetEntry, PresetState};
pub use fit::{PresetGroup, groups_for, offered};
use worker::{THUMBNAIL_MAX_SHADOW_STEPS, THUMBNAIL_MAX_STEPS, THUMBNAIL_SIZE, ThumbnailKey, ThumbnailWorker, VolumeStamp};

/// Width of a card (thumbnail, name, description), points.
const CARD_WIDTH: f32 = 124.0;
/// Lines of a card's description (the whole text is in its tooltip).
const DESCRIPTION_LINES: f32 = 3.0;
/// How often the window looks for finished thumbnails while some render.
const POLL_INTERVAL: std::time::Duration = std::time::Duration::from_millis(100);

/// One preset's thumbnail on the current volume.
pub enum Thumbnail {
    /// Queued or rendering on the thumbnail thread.
    Rendering,
    Ready {
        image: RgbaImage,
        texture: egui::TextureHandle,
        /// Why the preset shows little of this volume, when it is plain.
        note: Option<String>,
    },
    Failed(String),
}

#[derive(Default)]
pub struct GalleryState {
    pub open: bool,
    /// The thumbnails of the current volume (those of a volume before are dropped).
    thumbnails: HashMap<ThumbnailKey, Thumbnail>,
    worker: Option<ThumbnailWorker>,
    /// Why the thumbnail thread did not start.
    pub error: Option<String>,
}

impl GalleryState {
    /// The thumbnail of the preset at `path` on the volume shown now, if requested.
    pub fn thumbnail(&self, volume: &CpuVolume, path: &Path) -> Option<&Thumbnail> {
        self.thumbnails.get(&ThumbnailKey::now(VolumeStamp::of(volume), path))
    }

    /// How many thumbnails are still rendering.
    pub fn rendering(&self) -> usize {
        self.thumbnails.values().filter(|t| matches!(t, Thumbnail::Rendering)).count()
    }

    /// How many thumbnails are cached (of every state).
    pub fn cached(&self) -> usize {
        self.thumbnails.len()
    }

    /// Brings the cache up to date for `volume` and the presets `offered`:
    /// collects finished thumbnails, drops those of another volume or an
    /// older file, and queues the missing ones. Never waits for the thread.
    fn refresh(&mut self, ctx: &egui::Context, render_state: &egui_wgpu::RenderState, volume: &Arc<CpuVolume>, offered: &[PathBuf]) {
        let stamp = VolumeStamp::of(volume);
        let wanted: HashSet<ThumbnailKey> = offered.iter().map(|p| ThumbnailKey::now(stamp, p)).collect();
        self.thumbnails.retain(|key, _| wanted.contains(key));
        if self.worker.is_none() && self.error.is_none() {
            let gpu = GpuContext::from_parts(render_state.device.clone(), render_state.queue.clone(), render_state.adapter.get_info());
            match ThumbnailWorker::spawn(gpu) {
                Ok(worker) => self.worker = Some(worker),
                Err(e) => self.error = Some(e.to_string()),
            }
        }
        let Some(worker) = &self.worker else { return };
        worker.want(stamp);
        for done in worker.finished() {
            let Some(slot) = self.thumbnails.get_mut(&done.key) else { continue };
            *slot = match done.image {
                Ok(worker::PresetImage { image, note }) => {
                    let size = [image.width() as usize, image.height() as usize];
                    let pixels = egui::ColorImage::from_rgba_unmultiplied(size, image.as_raw());
                    let name = format!("gallery {}", done.key.path.display());
                    let texture = ctx.load_texture(name, pixels, egui::TextureOptions::LINEAR);
                    Thumbnail::Ready { image, texture, note }
                }
                Err(e) => Thumbnail::Failed(e.to_string()),
            };
        }
        let mut thread_gone = false;
        for key in wanted {
            if let Entry::Vacant(slot) = self.thumbnails.entry(key) {
                thread_gone |= !worker.request(slot.key().clone(), volume.clone());
                slot.insert(Thumbnail::Rendering);
            }
        }
        if thread_gone {
            self.error = Some("the thumbnail thread stopped".to_owned());
            self.worker = None;
        }
        if self.rendering() > 0 {
            ctx.request_repaint_after(POLL_INTERVAL);
        }
    }
}

/// The gallery window (while open): thumbnails of `presets` on `volume`,
/// rendered on `render_state`'s device.
pub fn window(
    gallery: &mut GalleryState,
    presets: &PresetState,
    volume: Option<&Arc<CpuVolume>>,
    render_state: Option<&egui_wgpu::RenderState>,
    ctx: &egui::Context,
) -> Option<Action> {
    let scalar = volume.is_some_and(|v| v.volume.is_scalar());
    let paths: Vec<PathBuf> = offered(&presets.entries, scalar).iter().map(|e| e.path.clone()).collect();
    if let (Some(rs), Some(volume)) = (render_state, volume) {
        gallery.refresh(ctx, rs, volume, &paths);
    }
    let mut open = gallery.open;
    let mut clicked = None;
    egui::Window::new("Preset gallery")
        .open(&mut open)
        .default_pos(egui::pos2(466.0, 30.0))
        .default_size(egui::vec2(800.0, 730.0))
        .show(ctx, |ui| clicked = contents(gallery, presets, volume.map(|v| &**v), scalar, ui));
    gallery.open = open;
    clicked.map(Action::ApplyPreset)
}

/// The window's contents; returns the preset clicked.
fn contents(gallery: &GalleryState, presets: &PresetState, volume: Option<&CpuVolume>, scalar: bool, ui: &mut egui::Ui) -> Option<PathBuf> {
    let Some(volume) = volume else {
        ui.label("No volume yet: the thumbnails are rendered on the volume shown.");
        return None;
    };
    let [w, h] = THUMBNAIL_SIZE;
    let source = Path::new(&volume.volume.source).file_name().map_or(volume.volume.source.clone(), |n| n.to_string_lossy().into_owned());
    ui.add(
        egui::Label::new(format!(
            "Each preset on {source}, rendered in the background at {w} x {h}. Click one to apply it to this volume (Ctrl+Z undoes)."
        ))
        .wrap(),
    );
    let left_out = fit::left_out(&presets.entries, scalar);
    if left_out > 0 {
        ui.label(
            RichText::new(format!("{left_out} presets with a transfer function are left out: an RGBA volume does not use one.")).weak(),
        );
    }
    if let Some(e) = &gallery.error {
        ui.colored_label(ui.visuals().error_fg_color, e);
    }
    let loaded = presets.loaded.as_ref().map(|l| l.path.as_path());
    let mut clicked = None;
    egui::ScrollArea::vertical().auto_shrink(false).show(ui, |ui| {
        for &group in groups_for(scalar) {
            let entries = fit::entries_of(&presets.entries, group);
            if entries.is_empty() {
                continue;
            }
            ui.label(RichText::new(group.heading()).strong());
            let spacing = ui.spacing().item_spacing.x;
            let columns = (((ui.available_width() + spacing) / (CARD_WIDTH + spacing)).floor() as usize).max(1);
            egui::Grid::new(("gallery", group.heading())).spacing([spacing, 10.0]).show(ui, |ui| {
                for (i, entry) in entries.iter().enumerate() {
                    let thumbnail = gallery.thumbnail(volume, &entry.path);
                    if card(ui, entry, thumbnail, loaded == Some(entry.path.as_path())) {
                        clicked = Some(entry.path.clone());
                    }
                    if (i + 1) % columns == 0 {
                        ui.end_row();
                    }
                }
            });
            ui.add_space(6.0);
        }
    });
    clicked
}

/// One preset: its thumbnail (a placeholder while it renders) as a button,
/// its name and description; true when clicked.
fn card(ui: &mut egui::Ui, entry: &PresetEntry, thumbnail: Option<&Thumbnail>, selected: bool) -> bool {
    let [w, h] = THUMBNAIL_SIZE;
    let size = egui::vec2(w as f32, h as f32);
    let how = format!(
        "Thumbnail: {w} x {h} pixels, at most {THUMBNAIL_MAX_STEPS} steps and {THUMBNAIL_MAX_SHADOW_STEPS} shadow steps; \
         the preset's own settings apply when it is clicked"
    );
    let mut hover = format!("{}\n{}\n{how}", entry.description.as_deref().unwrap_or("(no description)"), entry.path.display());
    let mut note = None;
    let button = match thumbnail {
        Some(Thumbnail::Ready { texture, note: why, .. }) => {
            note = why.as_deref();
            egui::Button::image(egui::Image::new((texture.id(), size)))
        }
        Some(Thumbnail::Failed(e)) => {
            hover = format!("{hover}\nNo thumbnail: {e}");
            egui::Button::new(RichText::new("no thumbnail").small()).min_size(size)
        }
        Some(Thumbnail::Rendering) | None => egui::Button::new(RichText::new("rendering...").small().weak()).min_size(size),
    };
    let mut clicked = false;
    ui.allocate_ui_with_layout(egui::vec2(CARD_WIDTH, h as f32 + 60.0), egui::Layout::top_down(egui::Align::Center), |ui| {
        ui.set_width(CARD_WIDTH);
        if let Some(why) = note {
            hover = format!("{hover}\nLittle to see on this volume: {why}");
        }
        let response = ui.add(button.selected(selected)).on_hover_text(hover).accessible_name(format!("Apply preset {}", entry.name));
        clicked = response.clicked();
        let name = if entry.user { format!("{} (user)", entry.name) } else { entry.name.clone() };
        ui.add(egui::Label::new(RichText::new(name).strong()).truncate());
        let height = DESCRIPTION_LINES * ui.text_style_height(&egui::TextStyle::Small);
        let (rect, _) = ui.allocate_exact_size(egui::vec2(CARD_WIDTH, height), egui::Sense::hover());
        let mut text = ui.new_child(egui::UiBuilder::new().max_rect(rect).layout(egui::Layout::top_down(egui::Align::Min)));
        text.set_clip_rect(rect.intersect(ui.clip_rect()));
        // Why a thumbnail is empty, in place of the description (which is in the tooltip).
        let description = match note {
            Some(why) => RichText::new(format!("Little to see: {why}")).small().color(ui.visuals().warn_fg_color),
            None => RichText::new(entry.description.as_deref().unwrap_or("")).small().weak(),
        };
        text.add(egui::Label::new(description).wrap());
    });
    clicked
}
