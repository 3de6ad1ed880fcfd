#include "common/dicom_series.h"

#include <gdcmAttribute.h>
#include <gdcmFileMetaInformation.h>
#include <gdcmSequenceOfItems.h>
#include <gdcmImage.h>
#include <gdcmImageChangeTransferSyntax.h>
#include <gdcmImageWriter.h>
#include <gdcmMediaStorage.h>
#include <gdcmReader.h>
#include <gdcmTrace.h>
#include <gdcmUIDGenerator.h>
#include <gdcmWriter.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace pare::test {
namespace {

namespace fs = std::filesystem;

gdcm::TransferSyntax::TSType ts_of(DicomSyntax s) {
  switch (s) {
    case DicomSyntax::ExplicitLE: return gdcm::TransferSyntax::ExplicitVRLittleEndian;
    case DicomSyntax::ImplicitLE: return gdcm::TransferSyntax::ImplicitVRLittleEndian;
    case DicomSyntax::BigEndian: return gdcm::TransferSyntax::ExplicitVRBigEndian;
    case DicomSyntax::Rle: return gdcm::TransferSyntax::RLELossless;
    case DicomSyntax::JpegLossless: return gdcm::TransferSyntax::JPEGLosslessProcess14_1;
    case DicomSyntax::JpegLs: return gdcm::TransferSyntax::JPEGLSLossless;
    case DicomSyntax::Jpeg2000Lossless: return gdcm::TransferSyntax::JPEG2000Lossless;
  }
  return gdcm::TransferSyntax::ExplicitVRLittleEndian;
}

void put_string(gdcm::DataSet& ds, std::uint16_t g, std::uint16_t e, gdcm::VR vr, const std::string& value) {
  gdcm::DataElement de(gdcm::Tag(g, e));
  de.SetVR(vr);
  std::string v = value;
  if (v.size() % 2) v.push_back(vr == gdcm::VR::UI ? '\0' : ' ');
  de.SetByteValue(v.data(), gdcm::VL(std::uint32_t(v.size())));
  ds.Replace(de);
}


void read_file(const std::string& path, gdcm::Reader& r) {
  r.SetFileName(path.c_str());
  if (!r.Read()) throw std::runtime_error("cannot read " + path);
}

void write_file(const std::string& path, gdcm::Reader& r) {
  gdcm::Writer w;
  w.SetFile(r.GetFile());
  w.SetFileName(path.c_str());
  w.CheckFileMetaInformationOff();
  if (!w.Write()) throw std::runtime_error("cannot write " + path);
}

}  // namespace

std::vector<std::string> write_series(const Volume& v, const std::string& dir, const SeriesOptions& o) {
  gdcm::Trace::SetWarning(false);
  fs::create_directories(dir);
  gdcm::UIDGenerator uid;
  const std::string series = o.series_uid.empty() ? std::string(uid.Generate()) : o.series_uid;
  const std::string study = uid.Generate();
  const std::string frame = uid.Generate();
  const auto& a = v.affine;
  double col0[3], col1[3];
  for (int r = 0; r < 3; ++r) col0[r] = a[std::size_t(4 * r)], col1[r] = a[std::size_t(4 * r + 1)];
  const double s0 = std::sqrt(col0[0] * col0[0] + col0[1] * col0[1] + col0[2] * col0[2]);
  const double s1 = std::sqrt(col1[0] * col1[0] + col1[1] * col1[1] + col1[2] * col1[2]);
  // RAS -> LPS: x and y change sign.
  const double sign[3] = {-1, -1, 1};
  double dircos[6];
  for (int r = 0; r < 3; ++r) dircos[r] = sign[r] * col0[r] / s0, dircos[3 + r] = sign[r] * col1[r] / s1;

  gdcm::PixelFormat pf;
  switch (v.type) {
    case ScalarType::UInt8: pf = gdcm::PixelFormat::UINT8; break;
    case ScalarType::Int8: pf = gdcm::PixelFormat::INT8; break;
    case ScalarType::UInt16: pf = gdcm::PixelFormat::UINT16; break;
    case ScalarType::Int16: pf = gdcm::PixelFormat::INT16; break;
    case ScalarType::UInt32: pf = gdcm::PixelFormat::UINT32; break;
    case ScalarType::Int32: pf = gdcm::PixelFormat::INT32; break;
    default: throw std::runtime_error("write_series: integer volumes only");
  }
  const std::size_t slice_bytes = v.dims[0] * v.dims[1] * v.voxel_bytes();
  std::vector<std::string> paths;
  for (std::uint64_t k = 0; k < v.dims[2]; ++k) {
    gdcm::SmartPointer<gdcm::Image> im = new gdcm::Image;
    im->SetNumberOfDimensions(2);
    im->SetDimension(0, unsigned(v.dims[0]));
    im->SetDimension(1, unsigned(v.dims[1]));
    im->SetPixelFormat(pf);
    im->SetPhotometricInterpretation(gdcm::PhotometricInterpretation::MONOCHROME2);
    im->SetTransferSyntax(gdcm::TransferSyntax::ExplicitVRLittleEndian);
    gdcm::DataElement pixel(gdcm::Tag(0x7fe0, 0x0010));
    pixel.SetByteValue(reinterpret_cast<const char*>(v.data.data() + k * slice_bytes), gdcm::VL(std::uint32_t(slice_bytes)));
    im->SetDataElement(pixel);
    const auto p = v.to_world(0, 0, double(k));
    const double origin[3] = {-p[0], -p[1], p[2]};
    im->SetOrigin(origin);
    im->SetDirectionCosines(dircos);
    im->SetSpacing(0, s0);
    im->SetSpacing(1, s1);
    im->SetSpacing(2, 1.0);
    im->SetSlope(v.slope);
    im->SetIntercept(v.intercept);

    gdcm::ImageWriter w;
    gdcm::DataSet& ds = w.GetFile().GetDataSet();
    const char* sop = gdcm::MediaStorage::GetMSString(o.modality == "MR" ? gdcm::MediaStorage::MRImageStorage
                                                                        : gdcm::MediaStorage::CTImageStorage);
    put_string(ds, 0x0008, 0x0016, gdcm::VR::UI, sop);
    put_string(ds, 0x0008, 0x0018, gdcm::VR::UI, uid.Generate());
    put_string(ds, 0x0008, 0x0060, gdcm::VR::CS, o.modality);
    put_string(ds, 0x0008, 0x103e, gdcm::VR::LO, o.description);
    put_string(ds, 0x0020, 0x000d, gdcm::VR::UI, study);
    put_string(ds, 0x0020, 0x000e, gdcm::VR::UI, series);
    put_string(ds, 0x0020, 0x0052, gdcm::VR::UI, frame);
    // InstanceNumber deliberately runs backwards: slices must be ordered by position.
    put_string(ds, 0x0020, 0x0013, gdcm::VR::IS, std::to_string(v.dims[2] - k));
    put_string(ds, 0x0018, 0x0050, gdcm::VR::DS, "7");  // SliceThickness that must not be used as spacing
    if (o.syntax == DicomSyntax::ExplicitLE) {
      w.SetImage(*im);
    } else {
      gdcm::ImageChangeTransferSyntax change;
      change.SetTransferSyntax(ts_of(o.syntax));
      change.SetInput(*im);
      if (!change.Change()) throw std::runtime_error("GDCM cannot encode the test slice");
      w.SetImage(change.GetOutput());
    }
    // A scrambled number (k * 37 mod 1009) so name order is not slice order.
    char name[16];
    std::snprintf(name, sizeof name, "%s%04u", o.prefix.c_str(), unsigned((k * 37 + 11) % 1009));
    const std::string path = (fs::path(dir) / name).string();
    w.SetFileName(path.c_str());
    if (!w.Write()) throw std::runtime_error("GDCM cannot write " + path);
    // note: GDCM's writer keeps only two origin components of a 2-D image and
    // writes no geometry for MR: the Image Plane module is set here.
    gdcm::Reader r;
    read_file(path, r);
    gdcm::DataSet& out = r.GetFile().GetDataSet();
    char b[160];
    std::snprintf(b, sizeof b, "%.10g\\%.10g\\%.10g", origin[0], origin[1], origin[2]);
    put_string(out, 0x0020, 0x0032, gdcm::VR::DS, b);
    std::snprintf(b, sizeof b, "%.8g\\%.8g\\%.8g\\%.8g\\%.8g\\%.8g", dircos[0], dircos[1], dircos[2], dircos[3],
                  dircos[4], dircos[5]);
    put_string(out, 0x0020, 0x0037, gdcm::VR::DS, b);
    std::snprintf(b, sizeof b, "%.10g\\%.10g", s1, s0);
    put_string(out, 0x0028, 0x0030, gdcm::VR::DS, b);
    write_file(path, r);
    paths.push_back(path);
  }
  return paths;
}

void set_dicom_string(const std::string& path, unsigned group, unsigned element, const std::string& vr,
                      const std::string& value, bool erase) {
  gdcm::Reader r;
  read_file(path, r);
  gdcm::DataSet& ds = r.GetFile().GetDataSet();
  if (erase) ds.Remove(gdcm::Tag(std::uint16_t(group), std::uint16_t(element)));
  else put_string(ds, std::uint16_t(group), std::uint16_t(element), gdcm::VR::GetVRType(vr.c_str()), value);
  write_file(path, r);
}

void set_pixel_data_length(const std::string& path, std::size_t bytes) {
  gdcm::Reader r;
  read_file(path, r);
  gdcm::DataElement de(gdcm::Tag(0x7fe0, 0x0010));
  de.SetVR(gdcm::VR::OW);
  std::vector<char> zeros(bytes);
  de.SetByteValue(zeros.data(), gdcm::VL(std::uint32_t(bytes)));
  r.GetFile().GetDataSet().Replace(de);
  write_file(path, r);
}

void set_dicom_us(const std::string& path, unsigned group, unsigned element, unsigned value) {
  gdcm::Reader r;
  read_file(path, r);
  gdcm::DataElement de{gdcm::Tag(std::uint16_t(group), std::uint16_t(element))};
  de.SetVR(gdcm::VR::US);
  const std::uint16_t v = std::uint16_t(value);
  de.SetByteValue(reinterpret_cast<const char*>(&v), 2);
  r.GetFile().GetDataSet().Replace(de);
  write_file(path, r);
}

void write_non_image(const std::string& path) {
  gdcm::Writer w;
  gdcm::DataSet& ds = w.GetFile().GetDataSet();
  gdcm::UIDGenerator uid;
  put_string(ds, 0x0008, 0x0016, gdcm::VR::UI, "1.2.840.10008.5.1.4.1.1.88.11");  // Basic Text SR
  put_string(ds, 0x0008, 0x0018, gdcm::VR::UI, uid.Generate());
  put_string(ds, 0x0008, 0x0060, gdcm::VR::CS, "SR");
  put_string(ds, 0x0020, 0x000e, gdcm::VR::UI, uid.Generate());
  w.GetFile().GetHeader().SetDataSetTransferSyntax(gdcm::TransferSyntax::ExplicitVRLittleEndian);
  w.SetFileName(path.c_str());
  if (!w.Write()) throw std::runtime_error("cannot write " + path);
}

void write_dicomdir(const std::string& path, const std::vector<std::string>& relative_files) {
  // note: GDCM's DICOMDIRGenerator wants full patient/study modules; a minimal
  // directory (PS3.3 F.3: one IMAGE record per file) is all a reader needs.
  gdcm::Writer w;
  gdcm::File& file = w.GetFile();
  gdcm::DataSet& ds = file.GetDataSet();
  gdcm::SmartPointer<gdcm::SequenceOfItems> sq = new gdcm::SequenceOfItems;
  sq->SetLengthToUndefined();
  for (const auto& f : relative_files) {
    gdcm::Item item;
    item.SetVLToUndefined();
    std::string id = f;
    for (char& c : id)
      if (c == '/') c = '\\';
    put_string(item.GetNestedDataSet(), 0x0004, 0x1430, gdcm::VR::CS, "IMAGE");
    put_string(item.GetNestedDataSet(), 0x0004, 0x1500, gdcm::VR::CS, id);
    sq->AddItem(item);
  }
  gdcm::DataElement de(gdcm::Tag(0x0004, 0x1220));
  de.SetVR(gdcm::VR::SQ);
  de.SetValue(*sq);
  de.SetVLToUndefined();
  ds.Insert(de);
  gdcm::FileMetaInformation& meta = file.GetHeader();
  gdcm::DataElement version(gdcm::Tag(0x0002, 0x0001));
  version.SetVR(gdcm::VR::OB);
  version.SetByteValue("\0\1", 2);
  meta.Replace(version);
  put_string(meta, 0x0002, 0x0002, gdcm::VR::UI, "1.2.840.10008.1.3.10");
  put_string(meta, 0x0002, 0x0003, gdcm::VR::UI, gdcm::UIDGenerator().Generate());
  put_string(meta, 0x0002, 0x0010, gdcm::VR::UI, "1.2.840.10008.1.2.1");
  meta.SetDataSetTransferSyntax(gdcm::TransferSyntax::ExplicitVRLittleEndian);
  w.CheckFileMetaInformationOff();
  w.SetFileName(path.c_str());
  if (!w.Write()) throw std::runtime_error("cannot write " + path);
}

std::vector<double> dicom_position(const std::string& path) {
  gdcm::Reader r;
  read_file(path, r);
  const gdcm::DataSet& ds = r.GetFile().GetDataSet();
  const gdcm::ByteValue* bv = ds.GetDataElement(gdcm::Tag(0x0020, 0x0032)).GetByteValue();
  std::string s(bv->GetPointer(), bv->GetLength());
  for (char& c : s)
    if (c == '\\') c = ' ';
  std::istringstream in(s);
  std::vector<double> out(3);
  in >> out[0] >> out[1] >> out[2];
  return out;
}

Volume sub_volume(const Volume& v, std::array<std::uint64_t, 3> first, std::array<std::uint64_t, 3> count,
                  std::array<std::uint64_t, 3> step) {
  Volume s;
  s.type = v.type;
  s.slope = v.slope;
  s.intercept = v.intercept;
  s.dims = count;
  const std::size_t e = v.voxel_bytes();
  s.data.resize(count[0] * count[1] * count[2] * e);
  std::size_t n = 0;
  for (std::uint64_t k = 0; k < count[2]; ++k)
    for (std::uint64_t j = 0; j < count[1]; ++j)
      for (std::uint64_t i = 0; i < count[0]; ++i, ++n) {
        const std::uint64_t src =
            ((first[2] + k * step[2]) * v.dims[1] + first[1] + j * step[1]) * v.dims[0] + first[0] + i * step[0];
        std::memcpy(s.data.data() + n * e, v.data.data() + src * e, e);
      }
  const auto o = v.to_world(double(first[0]), double(first[1]), double(first[2]));
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) s.affine[std::size_t(4 * r + c)] = v.affine[std::size_t(4 * r + c)] * double(step[std::size_t(c)]);
    s.affine[std::size_t(4 * r + 3)] = o[std::size_t(r)];
  }
  s.update_spacing();
  return s;
}

Volume as_int16(const Volume& v, double slope, double intercept) {
  Volume s = v;
  s.type = ScalarType::Int16;
  s.slope = slope;
  s.intercept = intercept;
  s.data.resize(v.voxel_count() * 2);
  for (std::uint64_t n = 0; n < v.voxel_count(); ++n) {
    const double value = v.raw(n) * v.slope + v.intercept;
    const auto raw = std::int16_t(std::lround((value - intercept) / slope));
    std::memcpy(s.data.data() + n * 2, &raw, 2);
  }
  return s;
}

void write_nifti(const Volume& v, const std::string& path) {
  std::vector<char> h(352, '\0');
  auto put = [&](std::size_t off, auto x) { std::memcpy(h.data() + off, &x, sizeof x); };
  put(0, std::int32_t(348));
  put(40, std::int16_t(3));
  for (int d = 0; d < 3; ++d) put(42 + 2 * std::size_t(d), std::int16_t(v.dims[std::size_t(d)]));
  put(48, std::int16_t(1));
  std::int16_t code = 0, bitpix = 0;
  switch (v.type) {
    case ScalarType::UInt8: code = 2, bitpix = 8; break;
    case ScalarType::Int16: code = 4, bitpix = 16; break;
    case ScalarType::UInt16: code = 512, bitpix = 16; break;
    case ScalarType::Float32: code = 16, bitpix = 32; break;
    default: throw std::runtime_error("write_nifti: type not drawn");
  }
  put(70, code);
  put(72, bitpix);
  put(76, 1.0f);
  for (int d = 0; d < 3; ++d) put(80 + 4 * std::size_t(d), float(v.spacing[std::size_t(d)]));
  put(108, 352.0f);
  put(112, float(v.slope));
  put(116, float(v.intercept));
  h[123] = 2;
  put(254, std::int16_t(1));
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) put(280 + 16 * std::size_t(r) + 4 * std::size_t(c), float(v.affine[std::size_t(4 * r + c)]));
  std::memcpy(h.data() + 344, "n+1\0", 4);
  std::ofstream f(path, std::ios::binary);
  f.write(h.data(), std::streamsize(h.size()));
  f.write(reinterpret_cast<const char*>(v.data.data()), std::streamsize(v.data.size()));
}

void rotate_affine(Volume& v, std::array<double, 3> axis, double degrees) {
  const double n = std::sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]);
  const double x = axis[0] / n, y = axis[1] / n, z = axis[2] / n;
  const double t = degrees * 3.14159265358979323846 / 180.0, c = std::cos(t), s = std::sin(t), C = 1 - c;
  const double R[3][3] = {{c + x * x * C, x * y * C - z * s, x * z * C + y * s},
                          {y * x * C + z * s, c + y * y * C, y * z * C - x * s},
                          {z * x * C - y * s, z * y * C + x * s, c + z * z * C}};
  std::array<double, 12> a = v.affine;
  for (int r = 0; r < 3; ++r)
    for (int col = 0; col < 4; ++col) {
      double sum = 0;
      for (int m = 0; m < 3; ++m) sum += R[r][m] * v.affine[std::size_t(4 * m + col)];
      a[std::size_t(4 * r + col)] = sum;
    }
  v.affine = a;
  v.update_spacing();
}

}  // namespace pare::test
