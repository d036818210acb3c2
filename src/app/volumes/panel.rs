//! The side panel's Volume section, and the running load's progress (also
//! shown in the view while nothing else is). The section edits the
//! [`VolumeState`] it is lent (the path field, a cancelled load); the volume
//! to open is the [`Action`] it returns.

use egui::RichText;

use crate::app::BUILTIN_VOLUMES;
use crate::app::action::Action;
use crate::app::volumes::VolumeState;
use crate::params::RenderParams;

/// What the Volume section is lent. (It is called `app` in [`section`], so
/// that the lines that show the volume read as they did.)
pub struct VolumeSection<'a> {
    pub volumes: &'a mut VolumeState,
    /// Hide the load time (snapshots).
    pub stable_readouts: bool,
    /// The parameters (read: `time` past a 3D volume's frame gets a warning).
    pub params: &'a RenderParams,
}

/// The Volume section: Open, the built-in and recent volumes, the path
/// field, the load in progress or its error, and the volume shown. Returns
/// the volumes or series asked for, in order.
pub fn section(app: VolumeSection<'_>, ui: &mut egui::Ui) -> Vec<Action> {
    let mut actions = Vec::new();
    let mut open = None;
    ui.horizontal(|ui| {
        if ui.button("Open...").on_hover_text("Open a raw volume file (or drop one on the window, or type its path below)").clicked() {
            match rfd::FileDialog::new().set_title("Open volume").pick_file() {
                Some(path) => open = Some(Action::OpenVolume(path.display().to_string())),
                None => {
                    let note = crate::app::volumes::path_field::no_dialog_reason()
                        .unwrap_or("No file chosen (or no desktop file dialog): type a path below.");
                    app.volumes.path_field.dialog_note = Some(note.to_owned());
                }
            }
        }
        egui::ComboBox::from_id_salt("builtin volumes")
            .selected_text("Built-in")
            .show_ui(ui, |ui| {
                for name in BUILTIN_VOLUMES {
                    if ui.selectable_label(false, name).clicked() {
                        open = Some(Action::OpenVolume(name.to_owned()));
                    }
                }
            })
            .response
            .accessible_name("Built-in volumes");
        if !app.volumes.recent.entries.is_empty() {
            let recent = app.volumes.recent.entries.clone();
            egui::ComboBox::from_id_salt("recent volumes")
                .selected_text("Recent")
                .show_ui(ui, |ui| {
                    for spec in recent {
                        if ui.selectable_label(false, &spec).clicked() {
                            open = Some(Action::OpenVolume(spec));
                        }
                    }
                })
                .response
                .accessible_name("Recent volumes");
        }
    });
    actions.extend(open);
    actions.extend(crate::app::volumes::path_field::ui(&mut app.volumes.path_field, ui));
    load_progress(app.volumes, app.stable_readouts, ui);
    if let Some(preview) = &app.volumes.preview {
        ui.add(egui::Label::new(RichText::new(preview.line()).color(ui.visuals().warn_fg_color)).wrap()).on_hover_text(format!(
            "Mip level {} of the {} x {} x {} volume, shown while the rest loads. Until it lands, export, the gallery, \
             convergence, the inspector and the slices work on the preview; the parameters are the full volume's already.",
            preview.of.level, preview.of.full_dims[0], preview.of.full_dims[1], preview.of.full_dims[2]
        ));
    }
    if !app.stable_readouts
        && let Some(line) = app.volumes.first_images.line()
    {
        ui.label(RichText::new(format!("Start-up: {line}")).weak().small());
    }
    if let Some(error) = &app.volumes.load_error {
        ui.colored_label(ui.visuals().error_fg_color, format!("Load failed: {error}"));
    }
    match &app.volumes.info {
        Some(v) => {
            // One line (the rest on hover), so the panel fits a 1280x800 window.
            let loaded = if app.stable_readouts { "-- ms".to_owned() } else { format!("{:.0} ms", v.load_seconds * 1e3) };
            let details = format!(
                "{:.1} MiB (+{:.1} MiB mips), {} mip levels, loaded in {loaded}",
                v.bytes as f64 / 1048576.0,
                v.bytes as f64 / 7.0 / 1048576.0,
                v.level_dims.len()
            );
            ui.add(egui::Label::new(format!("{}: {} x {} x {}", v.source, v.dims[0], v.dims[1], v.dims[2])).truncate())
                .on_hover_text(details);
        }
        None => {
            ui.label("No volume loaded");
        }
    }
    orientation_line(app.volumes.cpu.as_ref().map(|c| &c.volume), ui);
    actions.extend(crate::app::volumes::series::ui(&mut app.volumes.series, ui));
    // The loader's warnings (uneven or tilted DICOM slices, ...); its other notes go to the CLI only.
    if let Some(volume) = app.volumes.cpu.as_ref().map(|c| &c.volume) {
        for warning in volume.notes.iter().filter_map(|n| n.strip_prefix("warning: ")) {
            ui.add(egui::Label::new(RichText::new(warning).color(ui.visuals().warn_fg_color)).wrap());
        }
    }
    // SPEC §8: `time` past a 3D volume's one frame shows it, with a warning
    // (a 4D volume's time bar says the same under the view).
    if let Some(volume) = app.volumes.cpu.as_ref().map(|c| &c.volume).filter(|v| v.frame_count() == 1)
        && let Some(warning) = volume.time_warning(app.params.time)
    {
        ui.add(egui::Label::new(RichText::new(warning).color(ui.visuals().warn_fg_color)).wrap());
    }
    actions
}

/// The running load: its stage, a progress bar and Cancel (the current volume stays).
pub fn load_progress(volumes: &mut VolumeState, stable_readouts: bool, ui: &mut egui::Ui) {
    let Some(status) = volumes.loader.in_progress() else { return };
    let seconds = if stable_readouts { String::new() } else { format!(" ({:.1} s)", status.seconds) };
    let text = format!("Loading {}{seconds}: {}", status.spec, if status.stage.is_empty() { "starting" } else { &status.stage });
    let fraction = status.fraction;
    ui.horizontal(|ui| {
        stepped_spinner(ui, stable_readouts);
        ui.add(egui::Label::new(text).truncate());
    });
    let cancel = ui
        .horizontal(|ui| {
            let bar = match fraction {
                Some(f) => egui::ProgressBar::new(f).show_percentage(),
                None => egui::ProgressBar::new(0.0),
            };
            ui.add(bar.desired_width(180.0));
            ui.button("Cancel load").on_hover_text("Stop loading; the current volume stays").clicked()
        })
        .inner;
    if cancel {
        volumes.loader.cancel();
    }
}

/// Frames a second [`stepped_spinner`] asks for.
const SPINNER_STEPS_PER_SECOND: f64 = 4.0;

/// A spinner that turns an eighth of a turn at a time, a few times a second.
/// egui's own spinner (and an animated progress bar) asks for a new frame at
/// every display refresh; without a GPU each such frame is drawn by the CPU
/// cores the load itself runs on (docs/PERFORMANCE.md, "A first image while
/// a large file loads"). `still`: drawn at its first step, for snapshots.
fn stepped_spinner(ui: &mut egui::Ui, still: bool) {
    use std::f32::consts::TAU;
    let side = ui.spacing().interact_size.y;
    let (rect, _) = ui.allocate_exact_size(egui::vec2(side, side), egui::Sense::hover());
    let step = if still { 0.0 } else { (ui.input(|i| i.time) * SPINNER_STEPS_PER_SECOND).floor() as f32 };
    let start = step * TAU / 8.0;
    let radius = rect.height() / 2.0 - 2.0;
    let points: Vec<egui::Pos2> =
        (0..=24).map(|i| rect.center() + radius * egui::Vec2::angled(start + 0.75 * TAU * i as f32 / 24.0)).collect();
    ui.painter().add(egui::Shape::line(points, egui::Stroke::new(3.0, ui.visuals().strong_text_color())));
    if !still {
        ui.ctx().request_repaint_after(std::time::Duration::from_secs_f64(1.0 / SPINNER_STEPS_PER_SECOND));
    }
}

/// The volume's orientation code ("Orientation LPS"), when the file gives one.
fn orientation_line(volume: Option<&crate::volume::Volume>, ui: &mut egui::Ui) {
    let Some(o) = volume.and_then(|v| v.orientation) else { return };
    let oblique = if o.is_oblique() { " (oblique)" } else { "" };
    ui.label(format!("Orientation {}{oblique}", o.code())).on_hover_text(
        "Where the volume's +x, +y, +z point in the patient (L/R, P/A, S/I), as the file says: it names the slice views and their edges; the 3D view stays in the volume's axes",
    );
}
