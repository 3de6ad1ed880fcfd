// The same volume as NIfTI and as a DICOM series gives the same surface in the
// same place (axial and oblique); named CT isovalues work on HU volumes and are
// refused elsewhere; `pare extract|decimate|info DIR` end to end.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "common/dicom_series.h"
#include "pare/extract/extract.h"
#include "pare/extract/iso_names.h"
#include "pare/io/mesh_io.h"
#include "pare/io/volume_io.h"
#include "pare/metrics/compare.h"

namespace pare::test {
namespace {

namespace fs = std::filesystem;

class DicomSurface : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("pare_dicom_surface_" + std::to_string(getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  // A CT-like crop of Colin27: int16, slope 2, intercept -1024, 2 x 2 x 3 mm.
  static Volume crop() {
    auto colin = io::read_volume("/usr/share/mricron/templates/ch2.nii.gz");
    EXPECT_TRUE(colin) << colin.status().message();
    Volume s = sub_volume(colin.value(), {20, 20, 40}, {70, 90, 30}, {2, 2, 3});
    return as_int16(s, 2, -1024);
  }

  int pare(const std::string& args, std::string* err = nullptr) const {
    std::string cmd = "'" + std::string(PARE_BINARY) + "' " + args + " 2>'" + path("stderr.txt") + "' >'" +
                      path("stdout.txt") + "'";
    const int status = std::system(cmd.c_str());
    if (err) {
      std::ifstream in(path("stderr.txt"));
      *err = std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    }
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }

  fs::path dir_;
};

void expect_same_surface(const Volume& v, const std::string& nifti, const std::string& series) {
  auto a = io::read_volume(nifti);
  auto b = io::read_volume(series);
  ASSERT_TRUE(a) << a.status().message();
  ASSERT_TRUE(b) << b.status().message();
  extract::ExtractOptions o;
  o.iso = 25 * 2 - 1024 + 0.5;  // the scalp of this T1, in the crop's "HU"
  auto ma = extract::extract_mesh(a.value(), o);
  auto mb = extract::extract_mesh(b.value(), o);
  ASSERT_TRUE(ma && mb);
  ASSERT_GT(ma->triangle_count(), 1000u);
  // Same grid order, so the same vertices one for one; positions differ only by the
  // float rounding of the NIfTI sform and the DS text of the DICOM geometry.
  ASSERT_EQ(ma->triangle_count(), mb->triangle_count());
  ASSERT_EQ(ma->triangles, mb->triangles);
  double worst = 0;
  for (std::size_t n = 0; n < ma->positions.size(); ++n)
    worst = std::max(worst, double(std::fabs(ma->positions[n] - mb->positions[n])));
  auto cmp = metrics::compare_meshes(ma.value(), mb.value());
  ASSERT_TRUE(cmp) << cmp.status().message();
  std::printf("%llu voxels: %zu triangles both; largest vertex difference %.3g mm, Hausdorff %.3g mm\n",
              (unsigned long long)v.voxel_count(), ma->triangle_count(), worst, cmp->hausdorff.symmetric);
  EXPECT_LT(worst, 1e-3);
  EXPECT_LT(cmp->hausdorff.symmetric, 1e-3);
}

TEST_F(DicomSurface, NiftiAndDicomGiveTheSameSurfaceAxial) {
  const Volume v = crop();
  write_nifti(v, path("ct.nii"));
  write_series(v, path("ct"));
  expect_same_surface(v, path("ct.nii"), path("ct"));
}

TEST_F(DicomSurface, NiftiAndDicomGiveTheSameSurfaceOblique) {
  Volume v = crop();
  rotate_affine(v, {0.2, 1, 0.5}, -35);
  write_nifti(v, path("ct.nii"));
  SeriesOptions o;
  o.syntax = DicomSyntax::JpegLossless;
  write_series(v, path("ct"), o);
  expect_same_surface(v, path("ct.nii"), path("ct"));
}

TEST_F(DicomSurface, NamedIsoIsHuForCtAndRefusedOtherwise) {
  Volume v = sub_volume(crop(), {0, 0, 0}, {70, 90, 6}, {1, 1, 1});
  write_series(v, path("ct"));
  SeriesOptions mr;
  mr.modality = "MR";
  write_series(v, path("mr"), mr);
  write_nifti(v, path("ct.nii"));
  extract::ExtractOptions o;
  o.iso_name = "skin";
  extract::ExtractStats st;
  auto ct = io::read_volume(path("ct"));
  ASSERT_TRUE(ct);
  ASSERT_TRUE(extract::extract_mesh(ct.value(), o, &st));
  EXPECT_EQ(st.iso, -300);
  auto m = io::read_volume(path("mr"));
  ASSERT_TRUE(m);
  auto refused = extract::extract_mesh(m.value(), o);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.status().message().find("modality is MR"), std::string::npos) << refused.status().message();
  auto n = io::read_volume(path("ct.nii"));
  ASSERT_TRUE(n);
  refused = extract::extract_mesh(n.value(), o);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.status().message().find("NIfTI and NRRD never do"), std::string::npos) << refused.status().message();
  EXPECT_NE(extract::find_named_iso("bone"), nullptr);
  EXPECT_EQ(extract::find_named_iso("bone")->hu, 300);
}

TEST_F(DicomSurface, CommandLineReadsAFolder) {
  Volume v = sub_volume(crop(), {0, 0, 0}, {70, 90, 12}, {1, 1, 1});
  SeriesOptions o;
  o.syntax = DicomSyntax::Rle;
  write_series(v, path("ct"), o);
  SeriesOptions mr;
  mr.modality = "MR";
  write_series(v, path("mr"), mr);
  std::string err;
  ASSERT_EQ(pare("extract '" + path("ct") + "' --iso skin -o '" + path("skin.ply") + "'", &err), 0) << err;
  auto mesh = io::read_mesh(path("skin.ply"));
  ASSERT_TRUE(mesh) << mesh.status().message();
  EXPECT_GT(mesh->triangle_count(), 1000u);
  ASSERT_EQ(pare("decimate '" + path("ct") + "' --iso -300 --ratio 4 -o '" + path("small.ply") + "'", &err), 0) << err;
  ASSERT_EQ(pare("info '" + path("ct") + "'", &err), 0) << err;
  std::ifstream in(path("stdout.txt"));
  const std::string out((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(out.find("DICOM series"), std::string::npos) << out;
  EXPECT_NE(out.find("RLE Lossless"), std::string::npos) << out;
  EXPECT_EQ(pare("extract '" + path("mr") + "' --iso bone -o '" + path("bone.ply") + "'", &err), 1);
  EXPECT_NE(err.find("modality is MR"), std::string::npos) << err;
  EXPECT_EQ(pare("extract '" + path("ct") + "' --iso marrow -o '" + path("x.ply") + "'", &err), 2);
  EXPECT_NE(err.find("bone (300 HU)"), std::string::npos) << err;
}

}  // namespace
}  // namespace pare::test
