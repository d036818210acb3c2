"""Writes the wide RGB test files (pydicom 3.0.2, its own RLE encoder): a 24x8 RGB image of
16-bit samples whose two bytes differ, R = 2731 x + 1, G = 8191 y + 2, B = 65535 - 2731 x, as
rgb16_planar1.dcm (native explicit VR little endian, PlanarConfiguration 1) and rgb16_rle.dcm
(RLE Lossless). tests/dicom_forms.rs computes the same samples. Checks what pydicom decodes."""
import numpy as np
import pydicom
from pydicom.uid import RLELossless

y, x = np.mgrid[0:8, 0:24]
rgb = np.stack([2731 * x + 1, 8191 * y + 2, 65535 - 2731 * x], axis=-1).astype(np.uint16)
ds = pydicom.dcmread("SC_rgb_rle_16bit.dcm")
ds.decompress()
ds.Rows, ds.Columns = rgb.shape[:2]
ds.PlanarConfiguration = 1
ds.PixelData = np.ascontiguousarray(rgb.transpose(2, 0, 1)).astype("<u2").tobytes()
ds.save_as("rgb16_planar1.dcm", enforce_file_format=True)
assert (pydicom.dcmread("rgb16_planar1.dcm").pixel_array == rgb).all()
ds.PlanarConfiguration = 0
ds.PixelData = rgb.astype("<u2").tobytes()
ds.compress(RLELossless)
ds.save_as("rgb16_rle.dcm", enforce_file_format=True)
back = pydicom.dcmread("rgb16_rle.dcm")
assert back.file_meta.TransferSyntaxUID == RLELossless and (back.pixel_array == rgb).all()
print("rgb16:", rgb.shape, [int(v) for v in rgb[3, 5]], [round(int(v) * 255 / 65535) for v in rgb[3, 5]])
