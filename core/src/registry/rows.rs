//! The rows of the registry: every preset key once, in SPEC §4 order. Adding a
//! key is adding a row here (and its field in `RenderParams`).

use super::*;

const MARCHING: &[Stage] = &[Stage::Average, Stage::Composite, Stage::Shadows, Stage::Mip, Stage::Minip, Stage::Iso];
const SHADOWS: &[Stage] = &[Stage::Shadows];

/// Every preset key, in SPEC §4 order (the order presets are written); a
/// table's keys follow the table's row.
pub const PARAMS: &[Param] = &[
    // Neither this nor the two string keys below change a frame: `volume` is
    // loaded once, before a bench's cases.
    Param { key: "version", doc: "the preset format version: 1", used: |_| false, ..Param::BASE },
    Param {
        key: "stage",
        label: "Stage",
        doc: "the raymarching stage: the course's five, then MIP, MinIP and isosurface",
        kind: Kind::Choice {
            default: Stage::Shadows as usize,
            names: &Stage::NAMES,
            get: |p| p.stage as usize,
            set: |p, i| p.stage = Stage::ALL[i],
        },
        section: Section::Stage,
        shader: Shader::Variant,
        // Compare views override the stage through `Overrides::stage`, their main axis.
        ..Param::BASE
    },
    Param {
        key: "density",
        label: "Density C",
        doc: "a = 1 - exp(-C A dt / N); >= 0",
        kind: Kind::Float {
            default: 16.0,
            valid: FloatRange::closed(0.0, DENSITY_MAX, ">= 0 and <= 1e6"),
            get: |p| p.density,
            set: |p, v| p.density = v,
        },
        section: Section::Raymarch,
        control: Control::Log { smallest: 0.01, max: Some(200.0) },
        compare: Some("C"),
        shader: Shader::Uniform,
        ..Param::BASE
    },
    Param {
        key: "steps",
        label: "Steps N",
        doc: "samples along each view ray",
        kind: Kind::Int {
            default: 64,
            min: *limits::STEPS.start(),
            max: *limits::STEPS.end(),
            one_of: &[],
            get: |p| p.steps,
            set: |p, v| p.steps = v,
        },
        section: Section::Raymarch,
        control: Control::Log { smallest: 1.0, max: None },
        compare: Some("N"),
        sweep: Some(SweepAxis { levels: false, powers_of_two: (8, 1024), stages: MARCHING }),
        shader: Shader::Uniform,
        ..Param::BASE
    },
    Param {
        key: "shadow_steps",
        label: "Shadow steps S",
        doc: "samples along each shadow ray (stage 5)",
        kind: Kind::Int {
            default: 16,
            min: *limits::SHADOW_STEPS.start(),
            max: *limits::SHADOW_STEPS.end(),
            one_of: &[],
            get: |p| p.shadow_steps,
            set: |p, v| p.shadow_steps = v,
        },
        section: Section::Raymarch,
        control: Control::Log { smallest: 1.0, max: None },
        compare: Some("S"),
        sweep: Some(SweepAxis { levels: false, powers_of_two: (1, 256), stages: SHADOWS }),
        shader: Shader::Uniform,
        used: |p| p.stage == Stage::Shadows,
        ..Param::BASE
    },
    Param {
        key: "shadow_mip",
        label: "Shadow mip M",
        doc: "the mip level shadow rays read, clamped to the volume's last level",
        kind: Kind::Int { default: 4, min: 0, max: SHADOW_MIP_MAX, one_of: &[], get: |p| p.shadow_mip, set: |p, v| p.shadow_mip = v },
        section: Section::Raymarch,
        control: Control::MipLevel,
        compare: Some("M"),
        sweep: Some(SweepAxis { levels: true, powers_of_two: (0, 0), stages: SHADOWS }),
        turns_off: Some("shadow_mip_auto"),
        used: |p| p.stage == Stage::Shadows,
        ..Param::BASE
    },
    Param { key: "light_dir", doc: "towards the light, any non-zero length", ..Param::BASE },
    Param {
        key: "gamma",
        label: "Gamma",
        doc: "display gamma: colour^(1/gamma); > 0",
        kind: Kind::Float {
            default: 2.2,
            valid: FloatRange::above(0.0, GAMMA_MAX, "> 0 and <= 100").with_finite_reciprocal(),
            get: |p| p.gamma,
            set: |p, v| p.gamma = v,
        },
        section: Section::Raymarch,
        control: Control::Slider { min: 0.2, max: 4.0, log: false },
        ..Param::BASE
    },
    Param { key: "background", doc: "display-space RGB behind the volume", ..Param::BASE },
    Param {
        key: "volume",
        doc: "a path relative to the preset file, or builtin:house<N>",
        kind: Kind::Custom { string: true },
        used: |_| false,
        ..Param::BASE
    },
    Param { key: "description", doc: "one line shown in the UI", kind: Kind::Custom { string: true }, used: |_| false, ..Param::BASE },
    Param {
        key: "mode",
        label: "Mode",
        doc: "naive: SPEC's loops; faithful: the same image, lossless skipping; fast: approximations",
        kind: Kind::Choice {
            default: Mode::Faithful as usize,
            names: &Mode::NAMES,
            get: |p| p.mode as usize,
            set: |p, i| p.mode = Mode::ALL[i],
        },
        section: Section::Stage,
        control: Control::Menu,
        shader: Shader::Variant,
        compare: Some(""),
        ..Param::BASE
    },
    Param {
        key: "jitter",
        label: "Jitter",
        doc: "offset each ray's samples by a per-pixel blue-noise value (against wood-grain banding)",
        kind: Kind::Bool { default: false, get: |p| p.accel.jitter, set: |p, v| p.accel.jitter = v },
        write: Write::UnlessDefault,
        section: Section::Acceleration,
        control: Control::Check,
        shader: Shader::Switch { applies: |_, _| true },
        ..Param::BASE
    },
    Param {
        key: "jitter_seed",
        label: "Jitter seed",
        doc: "shifts the blue-noise mask of the jitter, so pictures stay reproducible",
        kind: Kind::Int {
            default: 0,
            min: 0,
            max: u32::MAX,
            one_of: &[],
            get: |p| p.accel.jitter_seed,
            set: |p, v| p.accel.jitter_seed = v,
        },
        write: Write::UnlessDefault,
        section: Section::Acceleration,
        control: Control::Drag,
        enabled_by: Some("jitter"),
        shader: Shader::Uniform,
        ..Param::BASE
    },
    Param {
        key: "early_termination",
        label: "Early termination",
        doc: "approximate: stop a ray once its opacity reaches the threshold",
        kind: Kind::Bool { default: false, get: |p| p.accel.early_termination, set: |p, v| p.accel.early_termination = v },
        write: Write::UnlessDefault,
        section: Section::Acceleration,
        control: Control::Check,
        shader: Shader::Switch { applies: |p, _| p.mode != Mode::Naive && p.stage.composites() },
        ..Param::BASE
    },
    Param {
        key: "termination_threshold",
        label: "Threshold",
        doc: "the opacity at which early termination stops a ray",
        kind: Kind::Float {
            default: 0.99,
            valid: FloatRange::above(0.0, 1.0, "in (0, 1]"),
            get: |p| p.accel.termination_threshold,
            set: |p, v| p.accel.termination_threshold = v,
        },
        write: Write::UnlessDefault,
        section: Section::Acceleration,
        control: Control::Slider { min: 0.5, max: 1.0, log: false },
        enabled_by: Some("early_termination"),
        shader: Shader::Uniform,
        ..Param::BASE
    },
    Param {
        key: "skipping",
        label: "Skipping",
        doc: "faithful and fast: lossless empty-space skipping",
        kind: Kind::Choice {
            default: Skipping::Range as usize,
            names: &Skipping::NAMES,
            get: |p| p.accel.skipping as usize,
            set: |p, i| p.accel.skipping = Skipping::ALL[i],
        },
        write: Write::UnlessDefault,
        section: Section::Acceleration,
        control: Control::Menu,
        shader: Shader::Variant,
        used: |p| p.mode != Mode::Naive,
        ..Param::BASE
    },
    Param {
        key: "macrocell_size",
        label: "Macrocell size",
        doc: "voxels per macrocell edge of the skipping grids",
        kind: Kind::Int {
            default: 4,
            min: 4,
            max: 32,
            one_of: &CELL_SIZES,
            get: |p| p.accel.macrocell_size,
            set: |p, v| p.accel.macrocell_size = v,
        },
        write: Write::UnlessDefault,
        section: Section::Acceleration,
        control: Control::Menu,
        unit: "voxels",
        used: |p| p.mode != Mode::Naive && p.accel.skipping != Skipping::Off,
        ..Param::BASE
    },
    Param {
        key: "light_volume_size",
        label: "Light volume",
        doc: "fast mode, stage 5: cells per axis of the precomputed illumination",
        kind: Kind::Int {
            default: 64,
            min: 8,
            max: 512,
            one_of: &[],
            get: |p| p.accel.light_volume_size,
            set: |p, v| p.accel.light_volume_size = v,
        },
        write: Write::UnlessDefault,
        section: Section::Acceleration,
        control: Control::Slider { min: 8.0, max: 512.0, log: true },
        shader: Shader::Uniform,
        used: |p| p.mode == Mode::Fast && p.stage == Stage::Shadows,
        ..Param::BASE
    },
    Param {
        key: "shadow_mip_auto",
        label: "auto",
        doc: "shadow_mip_auto: the level four above the coarsest, 16 texels along the longest axis (16^3 of a 256^3 volume)",
        kind: Kind::Bool { default: false, get: |p| p.shadow_mip_auto, set: |p, v| p.shadow_mip_auto = v },
        write: Write::UnlessDefault,
        // Drawn beside the shadow mip slider.
        used: |p| p.stage == Stage::Shadows,
        ..Param::BASE
    },
    Param {
        key: "shading",
        label: "Shade composite and shadows",
        doc: "Blinn-Phong with a central-difference gradient (SPEC §7); iso is always lit",
        kind: Kind::Bool { default: false, get: |p| p.shading, set: |p, v| p.shading = v },
        write: Write::UnlessDefault,
        section: Section::Surface,
        control: Control::Check,
        shader: Shader::Switch { applies: |p, _| p.stage.composites() },
        compare: Some("shaded"),
        used: |p| p.stage.composites(),
        ..Param::BASE
    },
    Param {
        key: "iso_value",
        doc: "stage 8: the first sample with f >= iso value; absent: the middle of the TF range",
        used: |p| p.stage == Stage::Iso,
        ..Param::BASE
    },
    Param {
        key: "time",
        label: "Time frame",
        doc: "SPEC §8: the frame of a 4D volume, 0-based (past the last: the last, with a warning)",
        kind: Kind::Int { default: 0, min: 0, max: limits::TIME_MAX, one_of: &[], get: |p| p.time, set: |p, v| p.time = v },
        write: Write::UnlessDefault,
        ..Param::BASE
    },
    Param {
        key: "label_volume",
        doc: "SPEC §8: a label volume's path, relative to the preset file",
        kind: Kind::Custom { string: true },
        write: Write::UnlessDefault,
        ..Param::BASE
    },
    Param {
        key: "classification",
        label: "Classification",
        doc: "SPEC §9: post (the TF at each sample) or preintegrated (its integral along each segment); stages 3-5 of scalar volumes",
        kind: Kind::Choice {
            default: 0,
            names: &Classification::NAMES,
            get: |p| p.classification as usize,
            set: |p, i| p.classification = Classification::ALL[i],
        },
        write: Write::UnlessDefault,
        // Beside jitter: both trade quality per step.
        section: Section::Acceleration,
        control: Control::Menu,
        shader: Shader::Variant,
        compare: Some(""),
        used: |p| matches!(p.stage, Stage::Average | Stage::Composite | Stage::Shadows),
        ..Param::BASE
    },
    Param {
        key: "accumulate",
        label: "Accumulate",
        doc: "SPEC §9: frames `volwb render` averages in linear light (each moves the jitter on)",
        kind: Kind::Int { default: 1, min: 1, max: 1024, one_of: &[], get: |p| p.accumulate, set: |p, v| p.accumulate = v },
        write: Write::UnlessDefault,
        // Swept with jitter forced on (`bench::converge`), against a many-step reference.
        sweep: Some(SweepAxis { levels: false, powers_of_two: (1, 64), stages: MARCHING }),
        ..Param::BASE
    },
    Param {
        key: "lod",
        doc: "SPEC §9: exact (every sample reads level 0) or auto (volwb render draws one level, whose voxel covers about a pixel, as a volume of its own; the workbench, --frames, bench and converge read level 0)",
        kind: Kind::Choice { default: 0, names: &Lod::NAMES, get: |p| p.lod as usize, set: |p, i| p.lod = Lod::ALL[i] },
        write: Write::UnlessDefault,
        ..Param::BASE
    },
    Param {
        key: "gpu_budget_mb",
        doc: "SPEC §9: GPU memory for volume data in MiB (0: the adapter's); a smaller budget renders in slabs, the same image",
        kind: Kind::Int {
            default: 0,
            min: 0,
            max: limits::BUDGET_MB_MAX,
            one_of: &[],
            get: |p| p.gpu_budget_mb,
            set: |p, v| p.gpu_budget_mb = v,
        },
        write: Write::UnlessDefault,
        ..Param::BASE
    },
    Param {
        key: "ram_budget_mb",
        doc: "SPEC §9: RAM for cached volume data in MiB (0: chosen from the machine)",
        kind: Kind::Int {
            default: 0,
            min: 0,
            max: limits::BUDGET_MB_MAX,
            one_of: &[],
            get: |p| p.ram_budget_mb,
            set: |p, v| p.ram_budget_mb = v,
        },
        write: Write::UnlessDefault,
        ..Param::BASE
    },
    Param { key: "transfer", doc: "the transfer function of a scalar volume (SPEC §6)", ..Param::BASE },
    Param { key: "lighting", doc: "Blinn-Phong coefficients (SPEC §7)", ..Param::BASE },
    Param {
        key: "lighting.ambient",
        label: "Ambient",
        doc: "lit = rgb (ambient + diffuse max(n.L, 0)) + specular max(n.H, 0)^shininess",
        kind: Kind::Float {
            default: 0.2,
            valid: FloatRange::closed(0.0, LIGHTING_MAX, ">= 0 and <= 1000"),
            get: |p| p.lighting.ambient,
            set: |p, v| p.lighting.ambient = v,
        },
        write: Write::UnlessDefault,
        section: Section::Surface,
        control: Control::Slider { min: 0.0, max: 2.0, log: false },
        shader: Shader::Uniform,
        ..Param::BASE
    },
    Param {
        key: "lighting.diffuse",
        label: "Diffuse",
        doc: "weight of max(n.L, 0)",
        kind: Kind::Float {
            default: 0.8,
            valid: FloatRange::closed(0.0, LIGHTING_MAX, ">= 0 and <= 1000"),
            get: |p| p.lighting.diffuse,
            set: |p, v| p.lighting.diffuse = v,
        },
        write: Write::UnlessDefault,
        section: Section::Surface,
        control: Control::Slider { min: 0.0, max: 2.0, log: false },
        shader: Shader::Uniform,
        ..Param::BASE
    },
    Param {
        key: "lighting.specular",
        label: "Specular",
        doc: "weight of the highlight",
        kind: Kind::Float {
            default: 0.3,
            valid: FloatRange::closed(0.0, LIGHTING_MAX, ">= 0 and <= 1000"),
            get: |p| p.lighting.specular,
            set: |p, v| p.lighting.specular = v,
        },
        write: Write::UnlessDefault,
        section: Section::Surface,
        control: Control::Slider { min: 0.0, max: 2.0, log: false },
        shader: Shader::Uniform,
        ..Param::BASE
    },
    Param {
        key: "lighting.shininess",
        label: "Shininess",
        doc: ">= 1: the highlight's exponent",
        kind: Kind::Float {
            default: 32.0,
            valid: FloatRange::closed(1.0, LIGHTING_MAX, ">= 1 and <= 1000"),
            get: |p| p.lighting.shininess,
            set: |p, v| p.lighting.shininess = v,
        },
        write: Write::UnlessDefault,
        section: Section::Surface,
        control: Control::Slider { min: 1.0, max: 256.0, log: true },
        shader: Shader::Uniform,
        ..Param::BASE
    },
    Param { key: "crop", write: Write::UnlessDefault, doc: "SPEC §8: the kept box in texture coordinates", ..Param::BASE },
    Param { key: "clip", write: Write::UnlessDefault, doc: "SPEC §8: up to 6 clip planes, each keeping n . p <= offset", ..Param::BASE },
    Param { key: "labels", write: Write::UnlessDefault, doc: "SPEC §8: how a label volume marks the image", ..Param::BASE },
    Param { key: "camera", doc: "the orbit camera (SPEC §2)", ..Param::BASE },
];
