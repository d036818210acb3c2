//! 12-bit JPEG extended (DCT, process 4) frames, which jpeg-decoder and zune-jpeg do not read:
//! decoded by libjpeg-turbo 3's TurboJPEG API (`tj3Decompress12`), compiled from the sources
//! vendored in `turbojpeg-sys` with cmake. The frame header is read first and must match the
//! DICOM header, and libjpeg-turbo is told to allocate no more than those pixels.

use turbojpeg_sys as tj;

/// A TurboJPEG decompressor, destroyed when dropped.
struct Decompressor(tj::tjhandle);

impl Drop for Decompressor {
    fn drop(&mut self) {
        // SAFETY: the handle came from tj3Init and is destroyed once.
        unsafe { tj::tj3Destroy(self.0) }
    }
}

impl Decompressor {
    fn new() -> Result<Self, String> {
        // SAFETY: tj3Init has no preconditions; a null handle is checked.
        let h = unsafe { tj::tj3Init(tj::TJINIT_TJINIT_DECOMPRESS as i32) };
        if h.is_null() { Err("libjpeg-turbo could not start a decompressor".into()) } else { Ok(Self(h)) }
    }

    /// libjpeg-turbo's message for the last error.
    fn error(&self) -> String {
        // SAFETY: the handle is live; tj3GetErrorStr returns a NUL-terminated string it owns.
        let text = unsafe { std::ffi::CStr::from_ptr(tj::tj3GetErrorStr(self.0)) };
        text.to_string_lossy().into_owned()
    }

    fn set(&self, param: tj::TJPARAM, value: i32) -> Result<(), String> {
        // SAFETY: the handle is live.
        if unsafe { tj::tj3Set(self.0, param as i32, value) } == 0 { Ok(()) } else { Err(self.error()) }
    }

    fn get(&self, param: tj::TJPARAM) -> i32 {
        // SAFETY: the handle is live.
        unsafe { tj::tj3Get(self.0, param as i32) }
    }
}

/// The `columns` x `rows` 12-bit greyscale samples of the JPEG stream `jpeg`.
pub(super) fn decode_jpeg12(jpeg: &[u8], columns: u32, rows: u32) -> Result<Vec<u16>, String> {
    let d = Decompressor::new()?;
    // No more than the DICOM header's pixels, and a bound on progressive scans.
    d.set(tj::TJPARAM_TJPARAM_MAXPIXELS, (columns as i64 * rows as i64).min(i32::MAX as i64) as i32)?;
    d.set(tj::TJPARAM_TJPARAM_SCANLIMIT, 500)?;
    d.set(tj::TJPARAM_TJPARAM_STOPONWARNING, 1)?;
    // SAFETY: the handle is live and `jpeg` is a readable buffer of its length.
    if unsafe { tj::tj3DecompressHeader(d.0, jpeg.as_ptr(), jpeg.len() as _) } != 0 {
        return Err(format!("libjpeg-turbo: {}", d.error()));
    }
    let (w, h) = (d.get(tj::TJPARAM_TJPARAM_JPEGWIDTH), d.get(tj::TJPARAM_TJPARAM_JPEGHEIGHT));
    let precision = d.get(tj::TJPARAM_TJPARAM_PRECISION);
    if (w as i64, h as i64) != (columns as i64, rows as i64) {
        return Err(format!("the JPEG frame is {w} x {h} pixels, but Columns/Rows say {columns} x {rows}"));
    }
    if !(9..=12).contains(&precision) || d.get(tj::TJPARAM_TJPARAM_LOSSLESS) == 1 {
        return Err(format!("a JPEG frame of {precision}-bit samples where a 12-bit DCT frame was expected"));
    }
    let mut out = vec![0i16; columns as usize * rows as usize];
    // SAFETY: `out` holds width x height samples of one component (TJPF_GRAY, pitch 0 =
    // width), the size the header just read says tj3Decompress12 writes.
    let rc = unsafe { tj::tj3Decompress12(d.0, jpeg.as_ptr(), jpeg.len() as _, out.as_mut_ptr(), 0, tj::TJPF_TJPF_GRAY) };
    if rc != 0 {
        return Err(format!("libjpeg-turbo: {}", d.error()));
    }
    Ok(out.into_iter().map(|v| v as u16).collect())
}
