"""Writes enhanced_mr_3frames.dcm (pydicom 3): MR_small.dcm's 64x64 int16 pixels + 100 k in
frame k, as an Enhanced MR multi-frame file whose frames lie at z = 2, 0, 1 slices of 0.8 mm
(PerFrameFunctionalGroupsSequence / PlanePositionSequence), with shared PixelSpacing
0.3125 \\ 0.625, SliceThickness 0.8 and rescale slope 2, intercept -10."""
import numpy as np
import pydicom
from pydicom.dataset import Dataset, FileMetaDataset
from pydicom.sequence import Sequence
from pydicom.uid import ExplicitVRLittleEndian

src = pydicom.dcmread("MR_small.dcm")
base = src.pixel_array.astype(np.int16)
frames = np.stack([base + 100 * k for k in range(3)])
zs = [2, 0, 1]
ds = Dataset()
ds.file_meta = FileMetaDataset()
ds.file_meta.TransferSyntaxUID = ExplicitVRLittleEndian
ds.file_meta.MediaStorageSOPClassUID = "1.2.840.10008.5.1.4.1.1.4.1"
ds.file_meta.MediaStorageSOPInstanceUID = "1.2.826.0.1.3680043.8.498.1001"
ds.SOPClassUID = "1.2.840.10008.5.1.4.1.1.4.1"
ds.SOPInstanceUID = "1.2.826.0.1.3680043.8.498.1001"
ds.SeriesInstanceUID = "1.2.826.0.1.3680043.8.498.1002"
ds.StudyInstanceUID = "1.2.826.0.1.3680043.8.498.1003"
ds.Modality = "MR"
ds.Rows = 64
ds.Columns = 64
ds.NumberOfFrames = 3
ds.SamplesPerPixel = 1
ds.PhotometricInterpretation = "MONOCHROME2"
ds.BitsAllocated = 16
ds.BitsStored = 16
ds.HighBit = 15
ds.PixelRepresentation = 1
shared = Dataset()
po = Dataset()
po.ImageOrientationPatient = [1, 0, 0, 0, 1, 0]
shared.PlaneOrientationSequence = Sequence([po])
pm = Dataset()
pm.PixelSpacing = [0.3125, 0.625]
pm.SliceThickness = 0.8
shared.PixelMeasuresSequence = Sequence([pm])
pv = Dataset()
pv.RescaleSlope = 2
pv.RescaleIntercept = -10
pv.RescaleType = "US"
shared.PixelValueTransformationSequence = Sequence([pv])
ds.SharedFunctionalGroupsSequence = Sequence([shared])
per = []
for k in range(3):
    f = Dataset()
    pp = Dataset()
    pp.ImagePositionPatient = [-83.9063, -91.2, 6.6406 + 0.8 * zs[k]]
    f.PlanePositionSequence = Sequence([pp])
    per.append(f)
ds.PerFrameFunctionalGroupsSequence = Sequence(per)
ds.PixelData = frames.tobytes()
ds.save_as("enhanced_mr_3frames.dcm", enforce_file_format=True)
