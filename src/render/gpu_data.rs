//! GPU-side structs and the WGSL generated from them. [`RaymarchUniforms`]
//! is the one table of the raymarch shader's uniform block: a row per derived
//! member (its name, Rust type and doc; [`WgslType`] gives its WGSL type),
//! then the registry's uniform keys ([`KeyUniforms`]). The shader's `Uniforms`
//! struct is generated from it ([`wgsl_uniforms`], the include
//! `registry:uniforms`), its layout is checked against WGSL's rules at
//! compile time ([`check_layout`]) and against naga's by `tests/shader.rs`.
//! The stage and mode numbers the shader compares `STAGE` and `MODE` with
//! are generated here too ([`wgsl_stage_mode_constants`]).

use glam::{Vec2, Vec3};

use super::segments::SegmentPlan;
use super::volume_texture::VolumeTexture;
use crate::camera::CameraFrame;
use crate::cut::MAX_CLIP_PLANES;
use crate::cut::region::KeptRegion;
use crate::params::{Mode, RenderParams, Stage, Transfer};
use crate::registry::{self, Kind, Value};
use crate::volume::light_reach::ReachOccupancy;

/// A Rust type that is a member of a WGSL uniform struct: its WGSL name and
/// its alignment there (WGSL's, which for a vec3 is 16 where Rust's is 4).
pub trait WgslType {
    /// Alignment in a uniform buffer, in bytes.
    const ALIGN: usize;
    /// The WGSL type.
    fn wgsl() -> String;
}

impl WgslType for f32 {
    const ALIGN: usize = 4;
    fn wgsl() -> String {
        "f32".to_owned()
    }
}

impl WgslType for u32 {
    const ALIGN: usize = 4;
    fn wgsl() -> String {
        "u32".to_owned()
    }
}

impl WgslType for Vec2 {
    const ALIGN: usize = 8;
    fn wgsl() -> String {
        "vec2f".to_owned()
    }
}

impl WgslType for Vec3 {
    const ALIGN: usize = 16;
    fn wgsl() -> String {
        "vec3f".to_owned()
    }
}

impl<const N: usize> WgslType for [[f32; 4]; N] {
    const ALIGN: usize = 16;
    fn wgsl() -> String {
        format!("array<vec4f, {N}>")
    }
}

/// One member of the uniform block as the shader declares it.
#[derive(Clone, Copy, Debug)]
pub struct UniformMember {
    pub name: &'static str,
    /// The WGSL type ([`WgslType::wgsl`]).
    pub wgsl: fn() -> String,
    /// Byte offset in the Rust struct (and so in the buffer).
    pub offset: usize,
    pub size: usize,
    /// WGSL's alignment of the type ([`WgslType::ALIGN`]).
    pub align: usize,
    /// The Rust doc comment's lines, carried into the WGSL.
    pub doc: &'static [&'static str],
}

/// Declares the uniform struct from its rows: the `#[repr(C)]` Pod struct
/// (the rows, then `keys`), [`DERIVED_BYTES`] and the rows as
/// [`UniformMember`]s (`DERIVED`), which the WGSL is generated from.
macro_rules! uniform_block {
    (
        $(#[$meta:meta])*
        pub struct $name:ident {
            $( $(#[doc = $doc:literal])* pub $field:ident: $ty:ty, )*
        }
    ) => {
        $(#[$meta])*
        #[repr(C)]
        #[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
        pub struct $name {
            $( $(#[doc = $doc])* pub $field: $ty, )*
            /// The registry's uniform keys, after every row.
            pub keys: KeyUniforms,
        }

        /// Bytes of the rows of [`RaymarchUniforms`] before [`KeyUniforms`]
        /// ([`check_layout`] proves there is no padding between them).
        const DERIVED_BYTES: usize = 0 $( + std::mem::size_of::<$ty>() )*;

        impl $name {
            /// The rows before `keys`, in order.
            pub const DERIVED: &'static [UniformMember] = &[$(
                UniformMember {
                    name: stringify!($field),
                    wgsl: <$ty as WgslType>::wgsl,
                    offset: std::mem::offset_of!($name, $field),
                    size: std::mem::size_of::<$ty>(),
                    align: <$ty as WgslType>::ALIGN,
                    doc: &[$($doc),*],
                },
            )*];
        }
    };
}

uniform_block! {
    /// `Uniforms` in the raymarch shader (generated, [`wgsl_uniforms`]): the
    /// values `src/render/` derives (camera, box, encodings, grids), then the
    /// registry's uniform keys ([`KeyUniforms`]). Every vec3 is followed by a
    /// 4-byte scalar so the uniform layout needs no hidden padding
    /// ([`check_layout`]). A new derived uniform is a row here and its value
    /// in [`RaymarchUniforms::new`].
    pub struct RaymarchUniforms {
        pub eye: Vec3,
        /// A scalar volume's TF position x of a stored 0
        /// ([`super::volume_texture::ScalarEncoding`]), from f64: x is
        /// `stored * tf_x_scale + tf_x_offset`, never a data value rebuilt in f32
        /// (which rounds away a narrow window far from 0, e.g. data near 1e6).
        pub tf_x_offset: f32,
        pub forward: Vec3,
        /// M, already clamped to the volume's last level.
        pub shadow_mip: f32,
        pub right: Vec3,
        pub inv_gamma: f32,
        pub up: Vec3,
        pub tan_half_fov: f32,
        /// Normalised, towards the light.
        pub light_dir: Vec3,
        pub aspect: f32,
        pub box_min: Vec3,
        /// x per stored unit of a scalar volume.
        pub tf_x_scale: f32,
        pub box_max: Vec3,
        /// The isosurface's search takes a sample whose filtered f_order lies
        /// at most this far below `iso_order` to the exact trilinear f of its
        /// 8 texels: a sampler's fixed-point weights and 8-bit results (lavapipe
        /// rounds a blend of alphas 254 and 255 to 1) err by less than 3/512 of
        /// the cell's spread plus 1/255, so every sample whose exact f reaches
        /// the iso value is checked, and the hit is SPEC's first one.
        pub iso_margin: f32,
        /// Display space (stages 1-3, misses).
        pub background: Vec3,
        /// Voxels per macrocell edge.
        pub cell_size: f32,
        /// `background ^ gamma` (the compositing stages).
        pub background_linear: Vec3,
        /// Unused: keeps `background_linear` padded.
        pub spare: f32,
        /// Level-0 voxels per axis.
        pub volume_dims: Vec3,
        /// The iso stage's value as f_order: in stored units for a scalar
        /// volume, an alpha for RGBA.
        pub iso_order: f32,
        /// Macrocells per axis.
        pub grid_dims: Vec3,
        /// Entries of the TF table minus one.
        pub tf_last: f32,
        /// World size of one cell of the light-reach grid of the shadow mip level.
        pub reach_cell: Vec3,
        /// The smallest and largest f_order any sample of the volume can read
        /// (stored units, widened for rounding): MIP and MinIP stop there.
        pub f_lo: f32,
        /// Cells per axis of that grid.
        pub reach_dims: Vec3,
        pub f_hi: f32,
        /// The iso surface's colour: the TF's rgb at the iso value (scalar volumes).
        pub iso_color: Vec3,
        /// The brightest a composited sample's rgb can be: 1, or with shading
        /// `ambient + diffuse + specular` (Blinn-Phong of an rgb in [0, 1]); the
        /// lossless termination test bounds what the rest of a ray adds with it.
        pub lit_max: f32,
        /// The full image in pixels.
        pub image_size: Vec2,
        /// Where this target's pixel (0, 0) lies in the full image.
        pub pixel_offset: Vec2,
        /// Primary samples per pass of a split stage 5 ([`crate::render::segments`]).
        pub segment_samples: u32,
        /// SPEC §8: how many of `clip` are planes.
        pub clip_count: u32,
        /// SPEC §8 `labels.mix`.
        pub label_mix: f32,
        /// SPEC §9: this accumulation frame's shift of every jitter offset
        /// ([`crate::reference::jitter_shift`]).
        pub jitter_shift: f32,
        /// SPEC §8: the crop box in world units (the rays' box; `box_min` and
        /// `box_max` stay the volume's, for texture coordinates).
        pub cut_min: Vec3,
        pub spare_cut_min: f32,
        pub cut_max: Vec3,
        pub spare_cut_max: f32,
        /// SPEC §8: the clip planes, unit normal (normalised in f64) and
        /// offset; the kept side has `n . p <= offset`.
        pub clip: [[f32; 4]; MAX_CLIP_PLANES],
        /// Out-of-core passes ([`crate::render::slabs`], SUBVOLUME): the bound
        /// slab's first level-0 voxel and its voxels per axis (apron included).
        pub sub_origin: Vec3,
        /// The axis the volume is cut along (0 x, 1 y, 2 z).
        pub slab_axis: u32,
        pub sub_dims: Vec3,
        /// Where this pass's slab starts and ends along `slab_axis` (world units).
        pub slab_lo: f32,
        pub slab_hi: f32,
        /// Which rays the pass marches: +1 those with a direction component
        /// `>= 0` along the axis, -1 the others.
        pub slab_sign: f32,
        /// [`crate::render::slabs::SlabPass::flags`] (`SLAB_FIRST_DRAW`,
        /// `SLAB_NO_LO`, `SLAB_NO_HI`).
        pub slab_flags: u32,
        /// The volume's level that the volume texture's level 0 is
        /// ([`super::volume_texture::VolumeTexture::coarse_base`]).
        pub coarse_base: u32,
    }
}

/// 32-bit words of [`RaymarchUniforms`] before [`KeyUniforms`].
const DERIVED_WORDS: usize = DERIVED_BYTES / 4;

/// Words of [`KeyUniforms`]: one per uniform key, then padding that rounds the
/// struct up to 16 bytes, as WGSL does.
pub const KEY_WORDS: usize = (DERIVED_WORDS + registry::uniform_count()).div_ceil(4) * 4 - DERIVED_WORDS;

/// The registry's uniform keys ([`registry::Shader::Uniform`]), one word
/// each in registry order (an `f32`'s bits, a `u32`, a boolean as 0 or 1, a
/// choice's index), then zero padding. The WGSL members are generated from
/// the same rows ([`wgsl_key_members`]).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct KeyUniforms {
    pub words: [u32; KEY_WORDS],
}

/// Whether `rows` are laid out as WGSL lays out a uniform struct of them:
/// each member at the end of the one before (Rust's `repr(C)` adds no
/// padding between these types) and that end a multiple of the member's
/// WGSL alignment, so WGSL adds none either; `end` is where the last ends.
pub const fn check_layout(rows: &[UniformMember], end: usize) -> bool {
    let mut at = 0;
    let mut i = 0;
    while i < rows.len() {
        let row = &rows[i];
        if row.offset != at || !at.is_multiple_of(row.align) {
            return false;
        }
        at += row.size;
        i += 1;
    }
    at == end
}

const _: () = assert!(check_layout(RaymarchUniforms::DERIVED, DERIVED_BYTES), "a row of RaymarchUniforms needs WGSL padding");
const _: () = assert!(std::mem::offset_of!(RaymarchUniforms, keys) == 4 * DERIVED_WORDS);
const _: () = assert!(std::mem::size_of::<RaymarchUniforms>().is_multiple_of(16));

impl KeyUniforms {
    /// The words of `params`.
    pub fn new(params: &RenderParams) -> Self {
        let mut words = [0; KEY_WORDS];
        for (word, row) in words.iter_mut().zip(registry::uniform_rows()) {
            *word = match row.get(params) {
                Some(Value::Int(n)) => n,
                Some(Value::Float(x)) => x.to_bits(),
                Some(Value::Bool(b)) => b as u32,
                Some(Value::Choice(i)) => i as u32,
                None => unreachable!("a uniform key is not custom (registry test)"),
            };
        }
        Self { words }
    }
}

/// The WGSL type of a uniform key's member.
fn wgsl_type(row: &registry::Param) -> &'static str {
    match row.kind {
        Kind::Float { .. } => "f32",
        _ => "u32",
    }
}

/// The shader's `Uniforms` struct, as WGSL (the shader library's generated
/// include `registry:uniforms`): the rows of [`RaymarchUniforms`] with their
/// docs, then [`wgsl_key_members`].
pub fn wgsl_uniforms() -> String {
    let mut out = String::from("struct Uniforms {\n");
    for row in RaymarchUniforms::DERIVED {
        for line in row.doc {
            out.push_str(&format!("    //{line}\n"));
        }
        out.push_str(&format!("    {}: {},\n", row.name, (row.wgsl)()));
    }
    out.push_str("    // The preset keys the shader reads as they are (core/src/registry/rows.rs,\n");
    out.push_str("    // `Shader::Uniform`), named after the key.\n");
    out.push_str(&wgsl_key_members());
    out.push_str("}\n");
    out
}

/// The members of `Uniforms` that [`KeyUniforms`] fills, as WGSL.
pub fn wgsl_key_members() -> String {
    let mut out = String::new();
    for row in registry::uniform_rows() {
        out.push_str(&format!("    {}: {}, // {}: {}\n", row.shader_name(), wgsl_type(row), row.key, row.doc));
    }
    for pad in registry::uniform_count()..KEY_WORDS {
        out.push_str(&format!("    _key_pad{pad}: u32,\n"));
    }
    out
}

/// The pipeline constants of the registry's switch keys
/// ([`registry::Shader::Switch`]), as WGSL (the generated include `registry:switches`).
pub fn wgsl_switch_constants() -> String {
    registry::switch_rows().map(|row| format!("// {}: {}\noverride {}: bool = false;\n", row.key, row.doc, row.shader_name())).collect()
}

/// The number the shader knows a stage by (`STAGE`, the `STAGE_*`
/// constants): [`Stage::number`], 1-8, the one numbering of stages.
pub fn stage_constant(stage: Stage) -> u32 {
    stage.number()
}

/// The number the shader knows a mode by (`MODE`, the `MODE_*` constants):
/// its place in [`Mode::ALL`].
pub fn mode_constant(mode: Mode) -> u32 {
    mode as u32
}

/// `STAGE` and `MODE` of a pipeline that sets neither (the compute entry
/// points).
const DEFAULT_STAGE: Stage = Stage::Shadows;
const DEFAULT_MODE: Mode = Mode::Faithful;

/// The stages' and modes' numbers and the pipeline constants `STAGE` and
/// `MODE`, as WGSL (the generated include `registry:stages`).
pub fn wgsl_stage_mode_constants() -> String {
    let mut out = String::new();
    for stage in Stage::ALL {
        out.push_str(&format!("const STAGE_{}: u32 = {}u;\n", stage.name().to_uppercase(), stage_constant(stage)));
    }
    for mode in Mode::ALL {
        out.push_str(&format!("const MODE_{}: u32 = {}u;\n", mode.name().to_uppercase(), mode_constant(mode)));
    }
    // The projections' coarse cells in f_ranges' .ba, as volume_texture uploads them.
    let coarse = super::volume_texture::COARSE_RANGE_FACTOR;
    out.push_str(&format!("const COARSE_RANGE_FACTOR: u32 = {coarse}u; // fine cells per coarse cell edge\n"));
    out.push_str(&format!("override STAGE: u32 = {}u; // STAGE_{}\n", stage_constant(DEFAULT_STAGE), DEFAULT_STAGE.name().to_uppercase()));
    out.push_str(&format!("override MODE: u32 = {}u; // MODE_{}\n", mode_constant(DEFAULT_MODE), DEFAULT_MODE.name().to_uppercase()));
    out
}

/// [`RaymarchUniforms::iso_margin`], in f_order units (alpha, or the stored
/// value normalised over the data range): 1/64, above the 3/512 + 1/255
/// that a sampler can err by.
pub const ISO_MARGIN: f32 = 1.0 / 64.0;

/// Entries of the GPU's TF table (SPEC §6 asks for at least 1024).
pub const TF_TABLE_SIZE: u32 = 4096;

impl RaymarchUniforms {
    /// The unit vector towards the light, normalized in f64: the squared
    /// length of an f32 direction can overflow or underflow f32.
    pub fn unit_light(params: &RenderParams) -> Vec3 {
        params.unit_light_dir()
    }

    /// Uniforms for a `width` x `height` image of `volume` with `params`.
    pub fn new(params: &RenderParams, volume: &VolumeTexture, width: u32, height: u32) -> Self {
        let frame = CameraFrame::new(&params.camera, width, height);
        let h = volume.half_extent;
        let gamma = params.gamma;
        let (grid_dims, cell) = volume.macrocell_geometry(params.accel.macrocell_size);
        let shadow_mip = params.effective_shadow_mip(volume.level_count);
        let (reach_dims, reach_cell) = ReachOccupancy::geometry(volume.dims, 2.0 * h);
        let dims_f32 = |d: [u32; 3]| Vec3::new(d[0] as f32, d[1] as f32, d[2] as f32);
        let encoding = volume.scalar_encoding();
        let tf_range = volume.data_range.map_or([0.0, 1.0], |r| params.transfer.effective_range(r));
        let [lo, hi] = tf_range.map(f64::from);
        let (tf_x_scale, tf_x_offset) = encoding.map_or((1.0, 0.0), |e| (e.scale as f64 / (hi - lo), (e.lo as f64 - lo) / (hi - lo)));
        let iso_value = params.effective_iso_value(volume.data_range);
        let iso_order = encoding.map_or(iso_value as f64, |e| (iso_value as f64 - e.lo as f64) / e.scale as f64);
        let iso_color = params.transfer.rgb_at(Transfer::position(tf_range, iso_value));
        let lighting = &params.lighting;
        let region = KeptRegion::new(-h.as_dvec3(), h.as_dvec3(), &params.crop, &params.clip);
        let mut clip = [[0.0; 4]; MAX_CLIP_PLANES];
        for (slot, (n, offset)) in clip.iter_mut().zip(&region.planes) {
            *slot = [n.x as f32, n.y as f32, n.z as f32, *offset as f32];
        }
        Self {
            eye: frame.eye.as_vec3(),
            tf_x_offset: tf_x_offset as f32,
            forward: frame.forward.as_vec3(),
            shadow_mip: shadow_mip as f32,
            right: frame.right.as_vec3(),
            inv_gamma: 1.0 / gamma,
            up: frame.up.as_vec3(),
            tan_half_fov: frame.tan_half_fov as f32,
            light_dir: Self::unit_light(params),
            aspect: frame.aspect as f32,
            box_min: -h,
            tf_x_scale: tf_x_scale as f32,
            box_max: h,
            iso_margin: ISO_MARGIN,
            background: params.background,
            cell_size: cell as f32,
            background_linear: params.background.powf(gamma),
            spare: 0.0,
            volume_dims: dims_f32(volume.dims),
            iso_order: iso_order as f32,
            grid_dims: dims_f32(grid_dims),
            tf_last: (TF_TABLE_SIZE - 1) as f32,
            reach_cell,
            f_lo: volume.f_extent[0],
            reach_dims: dims_f32(reach_dims),
            f_hi: volume.f_extent[1],
            iso_color,
            lit_max: if params.shading { lighting.ambient + lighting.diffuse + lighting.specular } else { 1.0 },
            image_size: Vec2::new(width as f32, height as f32),
            pixel_offset: Vec2::ZERO,
            segment_samples: SegmentPlan::of(params).map_or(params.steps, |plan| plan.samples),
            clip_count: region.planes.len() as u32,
            label_mix: params.labels.mix,
            jitter_shift: crate::reference::jitter_shift(params.accel.jitter_frame) as f32,
            cut_min: region.box_min.as_vec3(),
            spare_cut_min: 0.0,
            cut_max: region.box_max.as_vec3(),
            spare_cut_max: 0.0,
            clip,
            sub_origin: Vec3::ZERO,
            slab_axis: 2,
            sub_dims: dims_f32(volume.dims),
            slab_lo: 0.0,
            slab_hi: 0.0,
            slab_sign: 1.0,
            slab_flags: 0,
            coarse_base: volume.coarse_base,
            keys: KeyUniforms::new(params),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(offset: usize, size: usize, align: usize) -> UniformMember {
        UniformMember { name: "x", wgsl: f32::wgsl, offset, size, align, doc: &[] }
    }

    #[test]
    fn check_layout_refuses_rows_that_wgsl_would_pad() {
        // vec3f then f32: packed the same on both sides.
        assert!(check_layout(&[row(0, 12, 16), row(12, 4, 4)], 16));
        // f32 then vec3f: WGSL puts the vec3f at 16, repr(C) at 4.
        assert!(!check_layout(&[row(0, 4, 4), row(4, 12, 16)], 16));
        // A gap the Rust struct has (or a wrong total) is refused too.
        assert!(!check_layout(&[row(0, 4, 4), row(8, 4, 4)], 12));
        assert!(!check_layout(&[row(0, 4, 4)], 8));
        // The real table passes, and its generated struct names every row once.
        assert!(check_layout(RaymarchUniforms::DERIVED, DERIVED_BYTES));
        let wgsl = wgsl_uniforms();
        for r in RaymarchUniforms::DERIVED {
            assert_eq!(wgsl.matches(&format!("\n    {}: {},\n", r.name, (r.wgsl)())).count(), 1, "{}", r.name);
        }
    }
}
