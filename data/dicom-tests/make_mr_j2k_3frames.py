"""Writes mr_small_j2k_3frames.dcm (pydicom 3.0.2, pylibjpeg-openjpeg): MR_small.dcm's 64x64
int16 pixels + 100 k in frame k, as a multi-frame JPEG 2000 Lossless file without per-frame
positions (its frames are the slices in stored order), for the parallel frame decoding."""
import numpy as np
import pydicom
from pydicom.uid import JPEG2000Lossless

ds = pydicom.dcmread("MR_small.dcm")
frames = np.stack([ds.pixel_array.astype(np.int16) + 100 * k for k in range(3)])
ds.NumberOfFrames = 3
ds.compress(JPEG2000Lossless, frames)
ds.save_as("mr_small_j2k_3frames.dcm", enforce_file_format=True)
back = pydicom.dcmread("mr_small_j2k_3frames.dcm").pixel_array
assert (back == frames).all()
print(back.shape, int(back.sum()), [int(back[k].sum()) for k in range(3)])
