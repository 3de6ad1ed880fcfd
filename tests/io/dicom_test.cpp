// DICOM series: series written here by GDCM from a crop of the mricron-data
// Colin27 head (one slice per file, LPS, CT with slope/intercept, oblique
// orientations, every transfer syntax GDCM encodes), read back exactly; and the
// refusals: gaps, duplicates, tilt, mixed slices, hostile files.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "common/dicom_series.h"
#include "io/io_test_util.h"
#include "pare/io/dicom.h"
#include "pare/io/volume_io.h"

namespace pare::test {
namespace {

namespace fs = std::filesystem;
constexpr const char* kColin = "/usr/share/mricron/templates/ch2.nii.gz";

// A small CT-like crop: int16 raw with slope 2 and intercept -1024 (HU = 2 raw - 1024),
// anisotropic (3 x 2 x 4 mm), through the head so every slice has structure.
const Volume& ct_crop() {
  static const Volume v = [] {
    auto colin = io::read_volume(kColin);
    EXPECT_TRUE(colin) << colin.status().message();
    Volume s = sub_volume(colin.value(), {10, 20, 30}, {48, 64, 24}, {3, 2, 4});
    s = as_int16(s, 1, 0);
    for (std::uint64_t n = 0; n < s.voxel_count(); ++n) {
      std::int16_t x;
      std::memcpy(&x, s.data.data() + 2 * n, 2);
      x = std::int16_t(x * 4 - 100);  // stored values beyond uint8, some negative
      std::memcpy(s.data.data() + 2 * n, &x, 2);
    }
    s.slope = 2, s.intercept = -1024;
    return s;
  }();
  return v;
}

void expect_same_volume(const Volume& got, const Volume& want, double tol_mm = 1e-4) {
  ASSERT_EQ(got.dims, want.dims);
  ASSERT_EQ(got.type, want.type);
  EXPECT_EQ(got.slope, want.slope);
  EXPECT_EQ(got.intercept, want.intercept);
  EXPECT_TRUE(got.data == want.data) << "voxel values differ";
  for (std::size_t n = 0; n < 12; ++n) EXPECT_NEAR(got.affine[n], want.affine[n], tol_mm) << "affine[" << n << "]";
}

Result<Volume> read(const std::string& path, io::VolumeReadInfo* info = nullptr, std::string series = {}) {
  io::DicomReadOptions o;
  o.series_uid = std::move(series);
  return io::read_volume(path, info, o);
}

// An error that names `file` and says `what`.
::testing::AssertionResult refused(const Result<Volume>& r, const std::string& file, const std::string& what) {
  if (r) return ::testing::AssertionFailure() << "accepted";
  const std::string& m = r.status().message();
  if (m.find(file) == std::string::npos) return ::testing::AssertionFailure() << "does not name " << file << ": " << m;
  if (m.find(what) == std::string::npos) return ::testing::AssertionFailure() << "does not say '" << what << "': " << m;
  return ::testing::AssertionSuccess() << m;
}

TEST(Dicom, SeriesReadsBackExactlyInLpsWithRescaleAndHounsfield) {
  ScratchDir dir;
  const auto files = write_series(ct_crop(), dir.file("ct"));
  EXPECT_EQ(io::volume_format_from_path(dir.file("ct")), io::VolumeFormat::Dicom);
  io::VolumeReadInfo info;
  auto v = read(dir.file("ct"), &info);
  ASSERT_TRUE(v) << v.status().message();
  expect_same_volume(v.value(), ct_crop());
  EXPECT_EQ(v->modality, "CT");
  EXPECT_TRUE(v->hounsfield);
  EXPECT_NEAR(v->spacing[0], 3, 1e-9);
  EXPECT_NEAR(v->spacing[1], 2, 1e-9);
  EXPECT_NEAR(v->spacing[2], 4, 1e-6);  // from positions, not SliceThickness (7)
  EXPECT_EQ(info.format, io::VolumeFormat::Dicom);
  EXPECT_EQ(info.dicom.series.slices, 24u);
  EXPECT_EQ(info.dicom.files, 24u);
  EXPECT_NE(info.dicom.transfer_syntax.find("Explicit VR Little Endian"), std::string::npos);
  // World position of voxel 0 is the first slice's ImagePositionPatient in LPS.
  const auto p = dicom_position(files.front());
  EXPECT_NEAR(v->affine[3], -p[0], 1e-6);
  EXPECT_NEAR(v->affine[7], -p[1], 1e-6);
  EXPECT_NEAR(v->affine[11], p[2], 1e-6);
}

TEST(Dicom, ObliqueOrientationKeepsTheWorldAffine) {
  ScratchDir dir;
  Volume v = ct_crop();
  rotate_affine(v, {1, 1, 0.3}, 30);
  write_series(v, dir.file("oblique"));
  auto got = read(dir.file("oblique"));
  ASSERT_TRUE(got) << got.status().message();
  expect_same_volume(got.value(), v, 1e-4);
}

class DicomSyntaxes : public ::testing::TestWithParam<DicomSyntax> {};

TEST_P(DicomSyntaxes, DecodeToTheSameVoxels) {
  ScratchDir dir;
  Volume v = sub_volume(ct_crop(), {0, 0, 0}, {48, 64, 6}, {1, 1, 1});
  SeriesOptions o;
  o.syntax = GetParam();
  write_series(v, dir.file("s"), o);
  io::VolumeReadInfo info;
  auto got = read(dir.file("s"), &info);
  ASSERT_TRUE(got) << got.status().message();
  expect_same_volume(got.value(), v);
  std::printf("transfer syntax %s\n", info.dicom.transfer_syntax.c_str());
}

INSTANTIATE_TEST_SUITE_P(GdcmCodecs, DicomSyntaxes,
                         ::testing::Values(DicomSyntax::ImplicitLE, DicomSyntax::BigEndian, DicomSyntax::Rle,
                                           DicomSyntax::JpegLossless, DicomSyntax::JpegLs,
                                           DicomSyntax::Jpeg2000Lossless));

TEST(Dicom, DicomdirListsTheFiles) {
  ScratchDir dir;
  const auto files = write_series(ct_crop(), dir.file("DISK/IMAGES"));
  std::vector<std::string> rel;
  for (const auto& f : files) rel.push_back(fs::relative(f, dir.file("DISK")).string());
  write_dicomdir(dir.file("DISK/DICOMDIR"), rel);
  auto v = read(dir.file("DISK/DICOMDIR"));
  ASSERT_TRUE(v) << v.status().message();
  expect_same_volume(v.value(), ct_crop());
}

TEST(Dicom, TheSeriesWithMostSlicesUnlessOneIsChosen) {
  ScratchDir dir;
  Volume small = sub_volume(ct_crop(), {0, 0, 0}, {48, 64, 5}, {1, 1, 1});
  SeriesOptions a, b;
  a.series_uid = "1.2.826.0.1.3680043.2.1125.1.1", a.prefix = "A";
  b.series_uid = "1.2.826.0.1.3680043.2.1125.1.2", b.prefix = "B", b.description = "scout";
  write_series(ct_crop(), dir.file("two"), a);
  write_series(small, dir.file("two"), b);
  io::VolumeReadInfo info;
  auto v = read(dir.file("two"), &info);
  ASSERT_TRUE(v) << v.status().message();
  EXPECT_EQ(v->dims[2], 24u);
  EXPECT_EQ(info.dicom.series.uid, a.series_uid);
  ASSERT_EQ(info.dicom.other_series.size(), 1u);
  EXPECT_EQ(info.dicom.other_series[0].slices, 5u);
  EXPECT_NE(info.warnings.find(b.series_uid), std::string::npos) << info.warnings;
  auto chosen = read(dir.file("two"), &info, b.series_uid);
  ASSERT_TRUE(chosen) << chosen.status().message();
  expect_same_volume(chosen.value(), small);
  EXPECT_TRUE(refused(read(dir.file("two"), nullptr, "1.2.3"), dir.file("two"), "no series"));
}

TEST(Dicom, NonImageObjectsAreSkippedAndCounted) {
  ScratchDir dir;
  write_series(ct_crop(), dir.file("ct"));
  write_file_bytes(dir.file("ct/README.txt"), "exported by the scanner\n");
  write_non_image(dir.file("ct/SR0001"));
  io::VolumeReadInfo info;
  auto v = read(dir.file("ct"), &info);
  ASSERT_TRUE(v) << v.status().message();
  EXPECT_EQ(info.dicom.not_dicom, 1u);
  EXPECT_EQ(info.dicom.non_image, 1u);
  EXPECT_NE(info.warnings.find("skipped 2"), std::string::npos) << info.warnings;
}

TEST(Dicom, AFolderWithoutImagesIsRefused) {
  ScratchDir dir;
  fs::create_directories(dir.file("empty"));
  write_file_bytes(dir.file("empty/notes.txt"), "nothing here\n");
  write_non_image(dir.file("empty/SR0001"));
  EXPECT_TRUE(refused(read(dir.file("empty")), dir.file("empty"), "no DICOM image series"));
}

TEST(Dicom, MissingSliceIsRefusedNamingIt) {
  ScratchDir dir;
  const auto f = write_series(ct_crop(), dir.file("ct"));
  fs::remove(f[10]);
  EXPECT_TRUE(refused(read(dir.file("ct")), f[11], "1 slice(s) missing between " + f[9]));
}

TEST(Dicom, DuplicatedSliceIsRefused) {
  ScratchDir dir;
  const auto f = write_series(ct_crop(), dir.file("ct"));
  fs::copy_file(f[7], dir.file("ct/ZZCOPY"));
  EXPECT_TRUE(refused(read(dir.file("ct")), "ZZCOPY", "duplicated slice"));
}

TEST(Dicom, UnevenSpacingIsRefusedNamingTheSlice) {
  ScratchDir dir;
  const auto f = write_series(ct_crop(), dir.file("ct"));
  auto p = dicom_position(f[5]);
  p[2] += 1.2;  // the slice step is 4 mm along z (axial)
  set_dicom_string(f[5], 0x0020, 0x0032, "DS",
                   std::to_string(p[0]) + "\\" + std::to_string(p[1]) + "\\" + std::to_string(p[2]));
  EXPECT_TRUE(refused(read(dir.file("ct")), f[5], "uneven slice spacing"));
}

TEST(Dicom, GantryTiltIsRefused) {
  ScratchDir dir;
  const auto f = write_series(ct_crop(), dir.file("ct"));
  for (std::size_t k = 0; k < f.size(); ++k) {
    auto p = dicom_position(f[k]);
    p[1] += 0.7 * double(k);  // posterior shift per slice: a tilted gantry's shear
    set_dicom_string(f[k], 0x0020, 0x0032, "DS",
                     std::to_string(p[0]) + "\\" + std::to_string(p[1]) + "\\" + std::to_string(p[2]));
  }
  auto r = read(dir.file("ct"));
  EXPECT_TRUE(refused(r, f[1], "gantry tilt"));
  EXPECT_EQ(r.status().code(), ErrorCode::Unsupported);
}

TEST(Dicom, MixedSizesAndOrientationsAreRefused) {
  ScratchDir dir;
  auto f = write_series(ct_crop(), dir.file("size"));
  set_dicom_us(f[3], 0x0028, 0x0010, 32);
  EXPECT_TRUE(refused(read(dir.file("size")), f[3], "mixed sizes"));
  f = write_series(ct_crop(), dir.file("orient"));
  set_dicom_string(f[4], 0x0020, 0x0037, "DS", "1\\0\\0\\0\\0\\-1");
  EXPECT_TRUE(refused(read(dir.file("orient")), f[4], "mixed orientations"));
}

TEST(Dicom, TruncatedFileIsRefusedNamingIt) {
  ScratchDir dir;
  const auto f = write_series(ct_crop(), dir.file("ct"));
  const std::string bytes = read_file_bytes(f[6]);
  write_file_bytes(f[6], bytes.substr(0, bytes.size() - 3000));
  EXPECT_TRUE(refused(read(dir.file("ct")), f[6], f[6]));
}

TEST(Dicom, AbsurdDimensionsAreRefusedBeforeAllocating) {
  ScratchDir dir;
  const auto f = write_series(sub_volume(ct_crop(), {0, 0, 0}, {48, 64, 3}, {1, 1, 1}), dir.file("ct"));
  for (const auto& p : f) {
    set_dicom_us(p, 0x0028, 0x0010, 65535);
    set_dicom_us(p, 0x0028, 0x0011, 65535);
  }
  EXPECT_TRUE(refused(read(dir.file("ct")), f[0], "absurd dimensions"));
}

TEST(Dicom, PixelDataLengthMismatchIsRefused) {
  ScratchDir dir;
  const auto f = write_series(ct_crop(), dir.file("ct"));
  set_pixel_data_length(f[2], 48 * 64 * 2 - 96);
  EXPECT_TRUE(refused(read(dir.file("ct")), f[2], "PixelData holds 6048 bytes"));
}

TEST(Dicom, PerSliceRescaleBecomesFloatValues) {
  ScratchDir dir;
  const Volume& ct = ct_crop();
  const auto f = write_series(ct, dir.file("ct"));
  set_dicom_string(f[3], 0x0028, 0x1052, "DS", "-1000");
  auto v = read(dir.file("ct"));
  ASSERT_TRUE(v) << v.status().message();
  EXPECT_EQ(v->type, ScalarType::Float32);
  EXPECT_DOUBLE_EQ(v->value(5, 6, 2), ct.value(5, 6, 2));
  EXPECT_DOUBLE_EQ(v->value(5, 6, 3), ct.value(5, 6, 3) + 24);
}

TEST(Dicom, MrHasNoHounsfieldUnits) {
  ScratchDir dir;
  SeriesOptions o;
  o.modality = "MR";
  write_series(sub_volume(ct_crop(), {0, 0, 0}, {48, 64, 4}, {1, 1, 1}), dir.file("mr"), o);
  auto v = read(dir.file("mr"));
  ASSERT_TRUE(v) << v.status().message();
  EXPECT_EQ(v->modality, "MR");
  EXPECT_FALSE(v->hounsfield);
}

TEST(Dicom, HostileBytesInMemoryFailWithTheirName) {
  const std::string junk(300, '\x7f');
  std::string preamble(132, '\0');
  preamble.replace(128, 4, "DICM");
  const std::string half = preamble + std::string("\x02\x00\x10\x00UI\x14\x00", 8) + "1.2.840.10008.1";
  const std::string cases[] = {junk, preamble, half};
  for (const std::string& bytes : cases) {
    const io::DicomMemoryFile one{"slice-0", as_bytes(bytes)};
    auto v = io::read_dicom_from_memory({&one, 1}, "folder");
    ASSERT_FALSE(v);
    // Junk is "not DICOM" (the folder has no series); a broken DICOM names the file.
    EXPECT_NE(v.status().message().find(&bytes == &cases[0] ? "folder" : "slice-0"), std::string::npos)
        << v.status().message();
  }
}

}  // namespace
}  // namespace pare::test
