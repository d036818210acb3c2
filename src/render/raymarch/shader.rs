//! The raymarch shader's source: the built-in join of `shaders/raymarch.wgsl`
//! and its modules, and the naga checks a source passes before it becomes
//! pipelines.

use super::super::RenderError;
use super::super::shader_lib;

/// The shader's entry file, under `shaders/` (it includes the rest).
pub const SHADER_ENTRY: &str = "raymarch.wgsl";
/// The shader as built into the binary: [`SHADER_ENTRY`] joined with what it
/// includes from [`shader_lib::BUILTIN_FILES`] (on first use). It derefs to
/// the joined WGSL.
pub const SHADER_SOURCE: BuiltinShader = BuiltinShader;
/// Where the shader's entry file lives in the source tree (hot reload, error
/// messages); its modules are beside it in `shaders/raymarch/`.
pub const SHADER_PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/shaders/raymarch.wgsl");

/// The built-in shader's joined source ([`SHADER_SOURCE`]).
#[derive(Clone, Copy, Debug)]
pub struct BuiltinShader;

impl std::ops::Deref for BuiltinShader {
    type Target = str;
    fn deref(&self) -> &str {
        static JOINED: std::sync::LazyLock<String> = std::sync::LazyLock::new(|| {
            // tests/shader.rs and shader_lib's tests resolve the same table.
            shader_lib::resolve_builtin(SHADER_ENTRY).unwrap_or_else(|e| panic!("built-in shader: {e}")).source
        });
        &JOINED
    }
}

impl AsRef<str> for BuiltinShader {
    fn as_ref(&self) -> &str {
        self
    }
}

/// Checks WGSL with naga, the same front end wgpu uses, so a broken shader
/// gives a readable error instead of a device error; returns the module. For
/// a joined source ([`shader_lib`]) the error starts with the file and line
/// of the first error, and naga's locations name their files.
pub fn validate_wgsl(source: &str, path: &str) -> Result<naga::Module, RenderError> {
    let module =
        naga::front::wgsl::parse_str(source).map_err(|e| shader_error(source, path, e.location(source), e.emit_to_string(source)))?;
    naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::empty())
        .validate(&module)
        .map_err(|e| shader_error(source, path, e.location(source), e.emit_to_string(source)))?;
    Ok(module)
}

fn shader_error(source: &str, path: &str, location: Option<naga::SourceLocation>, emitted: String) -> RenderError {
    let place = location.and_then(|l| {
        let (file, line) = shader_lib::origin(source, l.line_number as usize)?;
        Some(format!("{file}:{line}:{}: ", l.line_position))
    });
    RenderError::Shader {
        path: path.to_owned(),
        message: format!("{}{}", place.unwrap_or_default(), shader_lib::relocate(source, &emitted)),
    }
}

/// The raymarch shader's entry points. The split stage 5's are compiled only
/// when a frame needs them, so a shader without them is refused up front.
const ENTRY_POINTS: [&str; 6] = ["vs_main", "fs_main", "vs_segment", "fs_segment", "fs_resolve", "cs_light_volume"];

/// [`validate_wgsl`] for the raymarch shader: also every entry point it needs.
pub fn validate_raymarch_wgsl(source: &str, path: &str) -> Result<naga::Module, RenderError> {
    let module = validate_wgsl(source, path)?;
    if let Some(missing) = ENTRY_POINTS.iter().find(|&&name| !module.entry_points.iter().any(|e| e.name == name)) {
        let message = format!("no entry point `{missing}` (the raymarch shader needs {})", ENTRY_POINTS.join(", "));
        return Err(RenderError::Shader { path: path.to_owned(), message });
    }
    Ok(module)
}
