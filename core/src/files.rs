//! Files and folders the CLI, the workbench and the tests share: a preset's
//! relative `volume`, PNGs written atomically, and the private runtime folder
//! Mesa's drivers want before the first wgpu call.

use std::path::{Path, PathBuf};

use image::RgbaImage;

/// A preset's `volume` is relative to the preset file; built-ins stay as they are.
pub fn resolve_relative(volume: &str, preset_path: Option<&Path>) -> String {
    if volume.starts_with("builtin:") || Path::new(volume).is_absolute() {
        return volume.to_owned();
    }
    match preset_path.and_then(Path::parent) {
        Some(dir) => dir.join(volume).display().to_string(),
        None => volume.to_owned(),
    }
}

/// A PNG that could not be written (the disk, the folder, permissions).
#[derive(thiserror::Error, Debug)]
#[error("{}: could not write the image: {message}", path.display())]
pub struct WriteImageError {
    pub path: PathBuf,
    pub message: String,
}

/// Writes a PNG (RGBA8) through a temporary file in the same folder, so a
/// failure never leaves a partial file behind.
pub fn write_png_atomically(path: &Path, image: &RgbaImage) -> Result<(), WriteImageError> {
    crate::atomic_file::write_atomically(path, |w| {
        let encoder = image::codecs::png::PngEncoder::new(w);
        image::ImageEncoder::write_image(encoder, image.as_raw(), image.width(), image.height(), image::ExtendedColorType::Rgba8)
            .map_err(std::io::Error::other)
    })
    .map_err(|e| WriteImageError { path: path.to_owned(), message: e.to_string() })
}

/// Writes `frames` (RGBA8, all of one size) as an animated PNG (APNG) that
/// loops forever at `fps` frames per second, through a temporary file as
/// [`write_png_atomically`] does. Viewers without APNG show the first frame.
pub fn write_apng_atomically(path: &Path, frames: &[RgbaImage], fps: u16) -> Result<(), WriteImageError> {
    let fail = |message: String| WriteImageError { path: path.to_owned(), message };
    let Some(first) = frames.first() else { return Err(fail("no frames to animate".into())) };
    let (width, height) = first.dimensions();
    if frames.iter().any(|f| f.dimensions() != (width, height)) {
        return Err(fail("the frames differ in size".into()));
    }
    let count = u32::try_from(frames.len()).map_err(|_| fail("too many frames".into()))?;
    crate::atomic_file::write_atomically(path, |w| {
        let mut encoder = png::Encoder::new(w, width, height);
        encoder.set_color(png::ColorType::Rgba);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_animated(count, 0).map_err(std::io::Error::other)?;
        encoder.set_frame_delay(1, fps.max(1)).map_err(std::io::Error::other)?;
        let mut writer = encoder.write_header().map_err(std::io::Error::other)?;
        for frame in frames {
            writer.write_image_data(frame.as_raw()).map_err(std::io::Error::other)?;
        }
        writer.finish().map_err(std::io::Error::other)
    })
    .map_err(|e| fail(e.to_string()))
}

/// Makes `XDG_RUNTIME_DIR` name a private folder before the first wgpu call.
///
/// Mesa's Vulkan drivers (lavapipe included) print "XDG_RUNTIME_DIR is invalid
/// or not set in the environment" when it is unset, as it is in containers,
/// CI and `sudo`/`su` shells. When the variable is unset or does not name a
/// folder of ours with mode 0700, this creates `volwb-runtime-<uid>` (0700)
/// under the temporary folder and points the variable at it. A valid one (a
/// desktop session's `/run/user/<uid>`) is left alone, so the workbench still
/// finds the Wayland compositor. Only the first call does anything; on other
/// systems than Linux it does nothing.
pub fn ensure_private_runtime_dir() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        if let Some(dir) = private_runtime_dir() {
            // SAFETY: inside `Once`: a second caller waits until the variable is
            // set. `main` calls this before any thread starts, the test helpers
            // before their first wgpu call; wgpu and Mesa read the variable only
            // after this returns.
            unsafe { std::env::set_var("XDG_RUNTIME_DIR", dir) };
        }
    });
}

/// The folder to set `XDG_RUNTIME_DIR` to, or `None` to leave it as it is.
#[cfg(target_os = "linux")]
fn private_runtime_dir() -> Option<PathBuf> {
    use std::os::unix::fs::{DirBuilderExt, MetadataExt, PermissionsExt};

    // `/proc/self` belongs to the process's user: its uid without libc.
    let uid = std::fs::metadata("/proc/self").ok()?.uid();
    let is_private =
        |dir: &Path| std::fs::symlink_metadata(dir).is_ok_and(|m| m.is_dir() && m.uid() == uid && m.permissions().mode() & 0o777 == 0o700);
    if std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|dir| is_private(Path::new(&dir))) {
        return None;
    }
    let dir = std::env::temp_dir().join(format!("volwb-runtime-{uid}"));
    if std::fs::DirBuilder::new().mode(0o700).create(&dir).is_ok() {
        // The umask may have taken bits away; 0700 is what Mesa checks.
        let _ = std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700));
    }
    // Someone else's folder of that name, or a link: leave the variable alone.
    is_private(&dir).then_some(dir)
}

#[cfg(not(target_os = "linux"))]
fn private_runtime_dir() -> Option<PathBuf> {
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_volumes_follow_the_preset() {
        let preset = Path::new("/presets/a.toml");
        assert_eq!(resolve_relative("data/house64", Some(preset)), "/presets/data/house64");
        assert_eq!(resolve_relative("builtin:house32", Some(preset)), "builtin:house32");
        assert_eq!(resolve_relative("/abs/v.raw", Some(preset)), "/abs/v.raw");
        assert_eq!(resolve_relative("v.raw", None), "v.raw");
    }

    #[test]
    fn a_failed_write_names_the_file_and_leaves_nothing() {
        let dir = std::env::temp_dir().join("volwb-no-such-folder").join("out.png");
        let err = write_png_atomically(&dir, &RgbaImage::new(2, 2)).unwrap_err();
        assert!(err.to_string().starts_with(&format!("{}: could not write the image: ", dir.display())), "{err}");
        assert!(!dir.exists());
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn the_runtime_dir_is_private_after_the_call() {
        use std::os::unix::fs::PermissionsExt;
        ensure_private_runtime_dir();
        let dir = std::env::var_os("XDG_RUNTIME_DIR").expect("set");
        let meta = std::fs::metadata(&dir).unwrap();
        assert!(meta.is_dir());
        assert_eq!(meta.permissions().mode() & 0o777, 0o700, "{}", Path::new(&dir).display());
    }
}
