//! The side panel's transfer-function section (scalar volumes): the editor
//! over the volume's histogram. A drag is one undo step and marks the preset
//! modified through the app's history, like every other control.
//!
//! The editor widget is [`editor`], the edits it makes (GPU- and egui-free
//! but for a drag's `Vec2`) [`edits`], its colour maps [`colormap`], and the
//! gradient-opacity curve's editor [`gradient`], the joint histogram of value
//! and gradient magnitude it can show behind the curve [`joint`].

pub mod colormap;
pub mod editor;
pub mod edits;
pub mod gradient;
pub mod joint;

use std::sync::Arc;

use crate::app::CpuVolume;
use crate::app::transfer::editor::TransferEditor;
use crate::app::transfer::gradient::GradientEditor;
use crate::app::transfer::joint::{GRADIENT_BINS, JointHistogram, VALUE_BINS};
use crate::params::RenderParams;
use crate::volume::histogram::{DEFAULT_BINS, Histogram};

/// The editor's state and the histogram of the volume it was made for.
#[derive(Default)]
pub struct TransferUi {
    pub editor: TransferEditor,
    /// SPEC §8's gradient-opacity curve and its histogram of `g`.
    pub gradient: GradientEditor,
    histogram: Option<(u64, Arc<Histogram>)>,
    /// The joint histogram of value and gradient magnitude, made when the
    /// editor first shows it for a volume.
    joint: Option<(u64, Arc<JointHistogram>)>,
}

impl TransferUi {
    /// The histogram of `volume`, computed once per volume.
    pub fn histogram_for(&mut self, volume: &CpuVolume) -> Option<Arc<Histogram>> {
        if let Some((generation, h)) = &self.histogram
            && *generation == volume.generation
        {
            return Some(h.clone());
        }
        let h = Arc::new(Histogram::of_volume(&volume.volume, DEFAULT_BINS)?);
        self.histogram = Some((volume.generation, h.clone()));
        Some(h)
    }

    /// Takes the histogram of volume `generation` counted elsewhere (the
    /// loader thread), so the editor need not count it on the UI thread.
    pub fn seed_histogram(&mut self, generation: u64, histogram: Histogram) {
        self.histogram = Some((generation, Arc::new(histogram)));
    }

    /// The joint histogram of `volume` over `value_range`, computed once per volume.
    pub fn joint_for(&mut self, volume: &CpuVolume, value_range: [f32; 2]) -> Option<Arc<JointHistogram>> {
        if let Some((generation, h)) = &self.joint
            && *generation == volume.generation
        {
            return Some(h.clone());
        }
        let h = Arc::new(JointHistogram::of_volume(&volume.volume, value_range, VALUE_BINS, GRADIENT_BINS)?);
        self.joint = Some((volume.generation, h.clone()));
        Some(h)
    }
}

/// The TF section of a scalar volume: the editor's state, the parameters
/// whose TF it edits (and whose iso value it marks), the volume to read.
pub fn section(transfer_ui: &mut TransferUi, params: &mut RenderParams, volume: Option<&CpuVolume>, ui: &mut egui::Ui) {
    let Some(volume) = volume else { return };
    let Some(data_range) = volume.volume.data_range() else { return };
    let Some(histogram) = transfer_ui.histogram_for(volume) else { return };
    let joint = if transfer_ui.editor.joint_view { transfer_ui.joint_for(volume, histogram.range) } else { None };
    transfer_ui.editor.set_joint(joint);
    transfer_ui.editor.show(ui, &mut params.transfer, data_range, &histogram);
    // The iso stage's value, marked on the histogram (SPEC §7: data units).
    if params.stage == crate::params::Stage::Iso
        && let Some(g) = transfer_ui.editor.geometry()
    {
        let iso = params.effective_iso_value(Some(data_range));
        let x = g.screen_x(iso);
        if (g.plot.left()..=g.plot.right()).contains(&x) {
            let colour = egui::Color32::from_rgb(250, 90, 90);
            let painter = ui.painter_at(g.plot.union(g.bar));
            painter.vline(x, g.plot.y_range(), egui::Stroke::new(1.5, colour));
            painter.text(
                egui::pos2(x + 3.0, g.plot.top() + 12.0),
                egui::Align2::LEFT_TOP,
                format!("iso {}", crate::app::transfer::editor::format_value(iso, data_range)),
                egui::FontId::proportional(11.0),
                colour,
            );
        }
    }
    ui.label(egui::RichText::new("Ctrl + right drag in the view: window (left/right) and level (up/down)").weak());
    let range = params.transfer.effective_range(data_range);
    let gradients = transfer_ui.gradient.histogram_for(volume.generation, &volume.volume, range).unwrap_or_default();
    transfer_ui.gradient.show(ui, &mut params.transfer, &gradients);
}
