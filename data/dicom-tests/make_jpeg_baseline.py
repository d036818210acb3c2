"""Writes mr_small_jpeg_baseline.dcm (pydicom 3 + Pillow): MR_small.dcm's pixels scaled to
8 bits ((v - 127) * 255 // 2018), JPEG baseline encoded by Pillow at quality 90, as a
single-frame JPEG Baseline (Process 1) file with MR_small's geometry."""
import numpy as np
import pydicom
from io import BytesIO
from PIL import Image
from pydicom.encaps import encapsulate
from pydicom.uid import JPEGBaseline8Bit

ds = pydicom.dcmread("MR_small.dcm")
v = ds.pixel_array.astype(np.int32)
u8 = ((v - 127) * 255 // 2018).astype(np.uint8)
buf = BytesIO()
Image.fromarray(u8, mode="L").save(buf, format="JPEG", quality=90)
ds.BitsAllocated = 8
ds.BitsStored = 8
ds.HighBit = 7
ds.PixelRepresentation = 0
for tag in ["SmallestImagePixelValue", "LargestImagePixelValue", "WindowCenter", "WindowWidth"]:
    if tag in ds:
        del ds[tag]
ds.PixelData = encapsulate([buf.getvalue()])
ds["PixelData"].VR = "OB"
ds.file_meta.TransferSyntaxUID = JPEGBaseline8Bit
ds.save_as("mr_small_jpeg_baseline.dcm", enforce_file_format=True)
