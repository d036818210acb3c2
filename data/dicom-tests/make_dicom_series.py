"""Writes the small DICOM series of issue 26's series and geometry tests, and the PALETTE COLOR
files (pydicom 3, numpy; run here). Every image is 8 x 8 (palettes: 4 x 4), CT, int16, pixel
value = 100 * slice + row * 8 + column (palettes: see below), PixelSpacing 0.5 \\ 0.75.

- series/two/: three series in one folder.
  a1..a4.dcm: UID ...1.1, SeriesNumber 2, "axial", 4 slices at z = 0, 2, 4, 6.
  b1..b2.dcm: UID ...1.2, SeriesNumber 1, "scout", 2 slices at z = 0, 5.
  c1.dcm:     UID ...1.1 again (as pydicom's own test files share one), 4 x 4: a series of its own.
- series/uneven/: 5 slices at z = 0, 1, 2.2, 3, 4 (the third 0.2 mm off an even grid).
- series/missing/: 5 slices at z = 0, 1, 2, 4, 5 (the slice at 3 missing).
- series/tilted/: 4 slices 2 mm apart along z, each 2 * tan(10 deg) mm further along y (a gantry
  tilt of 10 degrees), orientation axial.
- sc_palette.dcm: 4 x 4 8-bit PALETTE COLOR, pixels 0..15, tables of 8 entries (8-bit, packed),
  first mapped value 2: red 0, 30, ..., 210; green 255 - that; blue 7 * entry.
- sc_palette16.dcm: 4 x 4 16-bit PALETTE COLOR, pixels 90 + 10 * k, tables of 256 16-bit
  entries, first mapped 100: red 257 * e, green 65535 - 257 * e, blue 128 * 257.
The colours pydicom's apply_color_lut gives are printed, for the tests to compare."""
import math
import os

import numpy as np
import pydicom
from pydicom.dataset import Dataset, FileMetaDataset
from pydicom.pixels import apply_color_lut
from pydicom.uid import CTImageStorage, ExplicitVRLittleEndian, SecondaryCaptureImageStorage

ROOT = "1.2.826.0.1.3680043.8.498.7726."


def image(path, uid, number, description, z, k, size=8, y=0.0, sop=CTImageStorage):
    meta = FileMetaDataset()
    meta.MediaStorageSOPClassUID = sop
    meta.MediaStorageSOPInstanceUID = f"{ROOT}2.{number}.{k}.{size}"
    meta.TransferSyntaxUID = ExplicitVRLittleEndian
    ds = Dataset()
    ds.file_meta = meta
    ds.SOPClassUID = sop
    ds.SOPInstanceUID = meta.MediaStorageSOPInstanceUID
    ds.Modality = "CT"
    ds.StudyInstanceUID = ROOT + "0"
    ds.SeriesInstanceUID = uid
    ds.SeriesNumber = number
    ds.SeriesDescription = description
    ds.InstanceNumber = k + 1
    ds.ImagePositionPatient = [0.0, y, z]
    ds.ImageOrientationPatient = [1, 0, 0, 0, 1, 0]
    ds.PixelSpacing = [0.5, 0.75]
    ds.SliceThickness = 1
    ds.Rows = ds.Columns = size
    ds.SamplesPerPixel = 1
    ds.PhotometricInterpretation = "MONOCHROME2"
    ds.BitsAllocated = 16
    ds.BitsStored = 16
    ds.HighBit = 15
    ds.PixelRepresentation = 1
    ds.RescaleSlope = 1
    ds.RescaleIntercept = 0
    px = (100 * k + np.arange(size * size)).astype(np.int16)
    ds.PixelData = px.tobytes()
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    ds.save_as(path, enforce_file_format=True)


for k, z in enumerate([0, 2, 4, 6]):
    image(f"series/two/a{k + 1}.dcm", ROOT + "1.1", 2, "axial", z, k)
for k, z in enumerate([0, 5]):
    image(f"series/two/b{k + 1}.dcm", ROOT + "1.2", 1, "scout", z, k)
image("series/two/c1.dcm", ROOT + "1.1", 2, "axial", 0, 0, size=4)
for k, z in enumerate([0, 1, 2.2, 3, 4]):
    image(f"series/uneven/s{k + 1}.dcm", ROOT + "1.3", 3, "uneven", z, k)
for k, z in enumerate([0, 1, 2, 4, 5]):
    image(f"series/missing/s{k + 1}.dcm", ROOT + "1.4", 4, "missing", z, k)
for k in range(4):
    image(f"series/tilted/s{k + 1}.dcm", ROOT + "1.5", 5, "tilted", 2.0 * k, k, y=2.0 * k * math.tan(math.radians(10)))


def palette(path, bits, pixels, first, tables, entry_bits):
    image(path, ROOT + "1.6", 6, "palette", 0, 0, size=4, sop=SecondaryCaptureImageStorage)
    ds = pydicom.dcmread(path)
    ds.Modality = "OT"
    for tag in ["RescaleSlope", "RescaleIntercept", "ImagePositionPatient", "ImageOrientationPatient"]:
        delattr(ds, tag)
    ds.PhotometricInterpretation = "PALETTE COLOR"
    ds.BitsAllocated = ds.BitsStored = bits
    ds.HighBit = bits - 1
    ds.PixelRepresentation = 0
    n = len(tables[0])
    dtype = np.uint8 if entry_bits == 8 else np.uint16
    for k, c in enumerate(["Red", "Green", "Blue"]):
        ds.add_new(0x00281101 + k, "US", [n % 65536, first, entry_bits])
        ds.add_new(0x00281201 + k, "OW", np.asarray(tables[k], dtype=dtype).tobytes())
    ds.PixelData = np.asarray(pixels, dtype=np.uint8 if bits == 8 else np.uint16).tobytes()
    ds.save_as(path, enforce_file_format=True)
    back = pydicom.dcmread(path)
    rgb = apply_color_lut(back.pixel_array, back)
    print(path, [tuple(int(c) for c in rgb.reshape(-1, 3)[i]) for i in [0, 1, 2, 5, 9, 15]])


e = np.arange(8)
palette("sc_palette.dcm", 8, range(16), 2, [30 * e, 255 - 30 * e, 7 * e], 8)
e = np.arange(256)
palette("sc_palette16.dcm", 16, [90 + 10 * k for k in range(16)], 100, [257 * e, 65535 - 257 * e, np.full(256, 128 * 257)], 16)
