"""Writes the JPEG-LS test files (pydicom 3.0.2, pyjpegls 1.5.1, which wraps CharLS):
mr_small_jpeg_ls_near3.dcm, MR_small.dcm's 64x64 pixels as JPEG-LS near-lossless with NEAR 3
(each value within 3 of MR_small's), and sc_rgb_jls_planar.dcm, SC_rgb_rle.dcm's colour bars as
JPEG-LS lossless with interleave mode 0 (one scan per component). Prints what pydicom decodes."""
import jpeg_ls
import numpy as np
import pydicom
from pydicom.encaps import encapsulate
from pydicom.uid import JPEGLSLossless, JPEGLSNearLossless

ds = pydicom.dcmread("MR_small.dcm")
original = ds.pixel_array
ds.compress(JPEGLSNearLossless, jls_error=3)
ds.save_as("mr_small_jpeg_ls_near3.dcm", enforce_file_format=True)
back = pydicom.dcmread("mr_small_jpeg_ls_near3.dcm").pixel_array
diff = np.abs(back.astype(np.int32) - original.astype(np.int32))
assert diff.max() <= 3 and diff.max() > 0
print("near3:", back.dtype, int(back.sum()), int(diff.max()), [int(back.flat[i]) for i in (0, 1, 4095)])

ds = pydicom.dcmread("SC_rgb_rle.dcm")
rgb = ds.pixel_array
ds.decompress()
stream = bytes(jpeg_ls.encode_array(np.ascontiguousarray(rgb.transpose(2, 0, 1)), 0, 0))
ds.PixelData = encapsulate([stream])
ds["PixelData"].VR = "OB"
ds["PixelData"].is_undefined_length = True
ds.PlanarConfiguration = 0
ds.file_meta.TransferSyntaxUID = JPEGLSLossless
ds.save_as("sc_rgb_jls_planar.dcm", enforce_file_format=True)
back = pydicom.dcmread("sc_rgb_jls_planar.dcm").pixel_array
assert (back == rgb).all()
print("planar rgb:", back.shape, int(back.sum()))
