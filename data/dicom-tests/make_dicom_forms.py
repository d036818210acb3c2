"""Writes the DICOM pixel-form test files of issue 26 (pydicom 3, numpy), from pydicom's MIT
test files MR_small.dcm and SC_rgb_rle.dcm (run here, with SC_rgb_rle.dcm beside this script):

- mr_small_padding.dcm: MR_small with rows 0..8 set to -2000, PixelPaddingValue -2000,
  RescaleSlope 2, RescaleIntercept -10.
- mr_small_padding_range.dcm: MR_small with rows 0..8 set to -2000 and rows 8..16 to
  -1500 + column, PixelPaddingValue -2000, PixelPaddingRangeLimit -1000 (both stored as US).
- sc_rgb_planar1.dcm: SC_rgb_rle's colour bars, native RGB, PlanarConfiguration 1.
- sc_ybr_full.dcm: the same bars as YBR_FULL (pydicom's convert_color_space), planar 0.
(sc_palette.dcm, once written here, is make_dicom_series.py's now.)"""
import numpy as np
import pydicom
from pydicom.pixels import convert_color_space
from pydicom.uid import ExplicitVRLittleEndian

mr = pydicom.dcmread("MR_small.dcm")


def padded(name, pixels, **extra):
    ds = pydicom.dcmread("MR_small.dcm")
    ds.file_meta.TransferSyntaxUID = ExplicitVRLittleEndian
    for k, v in extra.items():
        if isinstance(v, tuple):
            ds.add_new(k, *v)
        else:
            setattr(ds, k, v)
    ds.PixelData = pixels.astype(np.int16).tobytes()
    ds.save_as(name, enforce_file_format=True)


a = mr.pixel_array.astype(np.int16).copy()
a[0:8, :] = -2000
padded("mr_small_padding.dcm", a, PixelPaddingValue=("SS", -2000), RescaleSlope=2, RescaleIntercept=-10)
b = mr.pixel_array.astype(np.int16).copy()
b[0:8, :] = -2000
b[8:16, :] = -1500 + np.arange(64)[None, :]
# Stored as US, as some writers do for signed pixels: 63536 is -2000 and 64536 is -1000 in 16 bits.
padded("mr_small_padding_range.dcm", b, PixelPaddingValue=("US", 63536), PixelPaddingRangeLimit=("US", 64536))

rgb = pydicom.dcmread("SC_rgb_rle.dcm")
bars = rgb.pixel_array  # 100 x 100 x 3


def colour(name, data, photometric, planar):
    ds = pydicom.dcmread("SC_rgb_rle.dcm")
    ds.file_meta.TransferSyntaxUID = ExplicitVRLittleEndian
    ds.PhotometricInterpretation = photometric
    ds.PlanarConfiguration = planar
    ds.PixelData = (data.transpose(2, 0, 1) if planar else data).tobytes()
    ds.save_as(name, enforce_file_format=True)


colour("sc_rgb_planar1.dcm", bars, "RGB", 1)
colour("sc_ybr_full.dcm", convert_color_space(bars, "RGB", "YBR_FULL"), "YBR_FULL", 0)
