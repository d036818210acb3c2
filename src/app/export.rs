//! PNG export of the view or of the whole compare layout at a chosen size,
//! rendered offscreen on the app's device with the views' pipeline and volume
//! (the same pass as `volwb render`, so the same pixels), never a screen grab.

use std::path::{Path, PathBuf};

use image::RgbaImage;

use crate::metrics::difference_image;

use crate::app::WorkbenchApp;
use crate::app::background::{BackgroundTask, TaskError};
use crate::app::compare::{CompareState, Layout};
use crate::files::WriteImageError;

/// What to export.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExportTarget {
    /// One view: the single view, or compare view 0..4.
    View(usize),
    /// Every view of the compare layout, tiled as on screen.
    Layout,
}

pub struct ExportState {
    pub width: u32,
    pub height: u32,
    pub target: ExportTarget,
    pub path: String,
    /// The last export's result, as the section shows it: what was written,
    /// or why nothing was.
    pub status: Option<Result<Written, ExportFailure>>,
    /// The PNG being encoded and written on its thread.
    pub writing: Option<BackgroundTask<Result<Written, WriteImageError>>>,
    /// What writes the file: [`crate::files::write_png_atomically`] (tests put
    /// a failing one in its place).
    pub write_png: fn(&Path, &RgbaImage) -> Result<(), WriteImageError>,
}

/// A PNG an export wrote.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Written {
    pub path: PathBuf,
    pub width: u32,
    pub height: u32,
}

impl std::fmt::Display for Written {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "wrote {} ({}x{})", self.path.display(), self.width, self.height)
    }
}

/// Why an export wrote nothing: the image, the file or the export thread.
#[derive(Debug, thiserror::Error)]
pub enum ExportFailure {
    #[error(transparent)]
    Image(#[from] ExportError),
    #[error(transparent)]
    Write(#[from] WriteImageError),
    #[error(transparent)]
    Thread(#[from] TaskError),
}

impl Default for ExportState {
    fn default() -> Self {
        Self {
            width: 1024,
            height: 1024,
            target: ExportTarget::View(0),
            path: "volwb-export.png".to_owned(),
            status: None,
            writing: None,
            write_png: crate::files::write_png_atomically,
        }
    }
}

/// Largest exported side (the renderer's `--size` limit).
pub const MAX_EXPORT_SIDE: u32 = 16384;

/// Why a view's image could not be rendered or read back.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("size {width}x{height}: each side must be 1..={MAX_EXPORT_SIDE}")]
    Size { width: u32, height: u32 },
    #[error("choose a file to export to")]
    NoPath,
    #[error("no wgpu device")]
    NoDevice,
    #[error("the view resources are missing")]
    NoViewResources,
    /// The view has no image of the kind asked for (none finished, none shown).
    #[error("{0}")]
    NoImage(&'static str),
    #[error(transparent)]
    Render(#[from] crate::render::RenderError),
    /// Reading the texture back failed.
    #[error(transparent)]
    Readback(#[from] crate::render::readback::ReadbackError),
}

/// Pixel rects of a tiled layout of `width` x `height`, cells touching.
fn pixel_cells(layout: Layout, width: u32, height: u32) -> Vec<(usize, [u32; 4])> {
    let rect = egui::Rect::from_min_size(egui::Pos2::ZERO, egui::vec2(width as f32, height as f32));
    layout
        .cells(rect, 0.0)
        .into_iter()
        .map(|(i, r)| {
            let [x0, y0, x1, y1] = [r.min.x, r.min.y, r.max.x, r.max.y].map(|v| v.round() as u32);
            (i, [x0, y0, x1.max(x0 + 1), y1.max(y0 + 1)])
        })
        .collect()
}

impl WorkbenchApp {
    /// Renders view `index` (0 = the single view) at `width` x `height`.
    pub fn render_view_image(&self, index: usize, width: u32, height: u32) -> Result<RgbaImage, ExportError> {
        let params = if self.compare.enabled { self.compare.settings.view_params(&self.params, index) } else { self.params.clone() };
        let rs = self.render_state.as_ref().ok_or(ExportError::NoDevice)?;
        let renderer = rs.renderer.read();
        let resources = renderer.callback_resources.get::<crate::app::view::ViewResources>().ok_or(ExportError::NoViewResources)?;
        Ok(resources.render_image(&rs.device, &rs.queue, &params, width, height)?)
    }

    /// Reads back view `index`'s finished offscreen image, blocking.
    pub fn read_view_image(&self, index: usize) -> Result<RgbaImage, ExportError> {
        self.read_view_texture(|r| r.image_texture(index).ok_or("the view has no finished image"))
    }

    /// What view `index` shows right now, finished or not (a progressive
    /// frame's bands so far over the image before them).
    pub fn read_shown_image(&self, index: usize) -> Result<RgbaImage, ExportError> {
        self.read_view_texture(|r| r.shown_texture(index).ok_or("the view shows nothing yet"))
    }

    /// Reads back the texture `pick` chooses among the views', blocking.
    fn read_view_texture(
        &self,
        pick: impl FnOnce(&crate::app::view::ViewResources) -> Result<&wgpu::Texture, &'static str>,
    ) -> Result<RgbaImage, ExportError> {
        let rs = self.render_state.as_ref().ok_or(ExportError::NoDevice)?;
        let renderer = rs.renderer.read();
        let resources = renderer.callback_resources.get::<crate::app::view::ViewResources>().ok_or(ExportError::NoViewResources)?;
        let texture = pick(resources).map_err(ExportError::NoImage)?;
        let mut encoder = rs.device.create_command_encoder(&Default::default());
        let readback = crate::render::readback::ImageReadback::record(&rs.device, &mut encoder, texture);
        rs.queue.submit([encoder.finish()]);
        readback.read_blocking(&rs.device).map_err(ExportError::Readback)
    }

    /// The image an export of `target` at `width` x `height` writes.
    pub fn export_image(&self, target: ExportTarget, width: u32, height: u32) -> Result<RgbaImage, ExportError> {
        if !(1..=MAX_EXPORT_SIDE).contains(&width) || !(1..=MAX_EXPORT_SIDE).contains(&height) {
            return Err(ExportError::Size { width, height });
        }
        let layout = self.compare.layout;
        match target {
            ExportTarget::View(i) => self.render_view_image(i, width, height),
            ExportTarget::Layout if !self.compare.enabled => self.render_view_image(0, width, height),
            ExportTarget::Layout => match layout {
                Layout::Row(_) | Layout::Grid => {
                    let mut out = RgbaImage::from_pixel(width, height, image::Rgba([0, 0, 0, 255]));
                    for (i, [x0, y0, x1, y1]) in pixel_cells(layout, width, height) {
                        let cell = self.render_view_image(i, x1 - x0, y1 - y0)?;
                        image::imageops::replace(&mut out, &cell, x0 as i64, y0 as i64);
                    }
                    Ok(out)
                }
                Layout::Split => {
                    let (a, b) = (self.render_view_image(0, width, height)?, self.render_view_image(1, width, height)?);
                    let divider = (self.compare.split.clamp(0.0, 1.0) * width as f32).round() as u32;
                    Ok(RgbaImage::from_fn(width, height, |x, y| if x < divider { *a.get_pixel(x, y) } else { *b.get_pixel(x, y) }))
                }
                Layout::Difference => {
                    let (a, b) = (self.render_view_image(0, width, height)?, self.render_view_image(1, width, height)?);
                    Ok(difference_image(&a, &b, self.compare.diff_gain))
                }
            },
        }
    }

    /// Exports to the chosen path: renders on the GPU here, then encodes and
    /// writes the PNG on the export thread; the result (a failure or the
    /// thread's panic included) is shown in the panel.
    pub fn export_png(&mut self) {
        let e = &self.export;
        let path = PathBuf::from(e.path.trim());
        let (width, height) = (e.width, e.height);
        let image = if e.path.trim().is_empty() { Err(ExportError::NoPath) } else { self.export_image(e.target, width, height) };
        match image {
            Ok(image) => {
                let write = self.export.write_png;
                self.export.status = None;
                self.export.writing =
                    Some(BackgroundTask::spawn("export", move || write(&path, &image).map(|()| Written { path, width, height })));
            }
            Err(e) => self.export.status = Some(Err(e.into())),
        }
    }
}

impl ExportState {
    /// Collects a finished write; true while one is still running.
    pub fn poll(&mut self) -> bool {
        let Some(outcome) = self.writing.as_ref().map(|w| w.poll()) else { return false };
        match outcome {
            None => true,
            Some(result) => {
                // A panic on the thread is shown as the export's error.
                self.status = Some(match result {
                    Ok(written) => written.map_err(ExportFailure::Write),
                    Err(panicked) => Err(panicked.into()),
                });
                self.writing = None;
                false
            }
        }
    }
}

/// The Export section of the side panel: its own settings, and the view's
/// size and the compare layout to read. Returns whether Export was pressed.
pub fn section(e: &mut ExportState, compare_state: &CompareState, view_size: [u32; 2], ui: &mut egui::Ui) -> bool {
    ui.label(egui::RichText::new("Rendered offscreen at the chosen size, not a screen grab").weak());
    let compare = compare_state.enabled;
    let views = compare_state.layout.view_count();
    if !compare || matches!(e.target, ExportTarget::View(i) if i >= views) {
        e.target = if compare { ExportTarget::Layout } else { ExportTarget::View(0) };
    }
    ui.horizontal(|ui| {
        let label = ui.label("Size");
        ui.add(egui::DragValue::new(&mut e.width).range(1..=MAX_EXPORT_SIDE).suffix(" px")).labelled_by(label.id).on_hover_text("width");
        ui.label("x");
        ui.add(egui::DragValue::new(&mut e.height).range(1..=MAX_EXPORT_SIDE).suffix(" px")).accessible_name("Export height");
        if ui.button("View size").on_hover_text("The size the view has on screen").clicked() {
            let size = if compare { compare_state.drawn.first().map(|d| d.size) } else { Some(view_size) };
            if let Some([w, h]) = size.filter(|s| s[0] > 0 && s[1] > 0) {
                if compare && matches!(e.target, ExportTarget::Layout) && matches!(compare_state.layout, Layout::Row(_) | Layout::Grid) {
                    let rect = compare_state.drawn.iter().map(|d| d.rect).reduce(|a, b| a.union(b)).unwrap_or(egui::Rect::ZERO);
                    (e.width, e.height) = ((rect.width().round() as u32).max(1), (rect.height().round() as u32).max(1));
                } else {
                    (e.width, e.height) = (w, h);
                }
            }
        }
    });
    if compare {
        ui.horizontal(|ui| {
            let label = ui.label("What");
            let text = match e.target {
                ExportTarget::Layout => "Whole layout".to_owned(),
                ExportTarget::View(i) => format!("View {}", crate::app::compare::VIEW_NAMES[i]),
            };
            egui::ComboBox::from_id_salt("export target")
                .selected_text(text)
                .show_ui(ui, |ui| {
                    ui.selectable_value(&mut e.target, ExportTarget::Layout, "Whole layout");
                    for (i, name) in crate::app::compare::VIEW_NAMES.iter().enumerate().take(views) {
                        ui.selectable_value(&mut e.target, ExportTarget::View(i), format!("View {name}"));
                    }
                })
                .response
                .labelled_by(label.id);
        });
    }
    ui.horizontal(|ui| {
        let label = ui.label("File");
        ui.add(egui::TextEdit::singleline(&mut e.path).desired_width(150.0)).labelled_by(label.id);
        if ui.button("Choose...").on_hover_text("Pick the file (needs a desktop file dialog)").clicked()
            && let Some(path) = rfd::FileDialog::new()
                .set_title("Export PNG")
                .add_filter("PNG image", &["png"])
                .set_file_name("volwb-export.png")
                .save_file()
        {
            e.path = path.display().to_string();
        }
    });
    let writing = e.writing.is_some();
    let pressed = ui
        .horizontal(|ui| {
            let pressed = ui.add_enabled(!writing, egui::Button::new("Export")).clicked();
            if writing {
                ui.spinner();
                ui.label("writing the PNG");
            }
            pressed
        })
        .inner;
    match &e.status {
        Some(Ok(written)) => {
            ui.label(egui::RichText::new(written.to_string()).weak());
        }
        Some(Err(failure)) => {
            ui.colored_label(ui.visuals().error_fg_color, format!("Export failed: {failure}"));
        }
        None => {}
    }
    pressed
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_cells_cover_the_image() {
        let cells = pixel_cells(Layout::Row(3), 100, 50);
        assert_eq!(cells.iter().map(|(_, r)| r[2] - r[0]).sum::<u32>(), 100);
        assert_eq!(cells[0].1[0], 0);
        assert_eq!(cells[2].1[2], 100);
        let grid = pixel_cells(Layout::Grid, 101, 51);
        assert_eq!(grid[3].1[2..], [101, 51]);
    }
}
