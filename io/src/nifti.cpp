// NIfTI-1 single-file volumes (.nii, .nii.gz), after the NIfTI-1 header
// definition (nifti1.h, NIfTI DFWG 2004): a 348-byte header, optional
// extensions, the voxels from vox_offset.
#include <cmath>
#include <string>

#include "volume_common.h"

namespace pare::io::detail {
namespace {

constexpr std::size_t kHeaderBytes = 348;

// Byte offsets of the fields read, from nifti1.h.
enum : std::size_t {
  kSizeofHdr = 0,
  kDim = 40,
  kDatatype = 70,
  kBitpix = 72,
  kPixdim = 76,
  kVoxOffset = 108,
  kSclSlope = 112,
  kSclInter = 116,
  kXyztUnits = 123,
  kQformCode = 252,
  kSformCode = 254,
  kQuatern = 256,
  kQoffset = 268,
  kSrow = 280,
  kMagic = 344,
};

struct DatatypeEntry {
  std::int16_t code;
  ScalarType type;
};
constexpr DatatypeEntry kDatatypes[] = {
    {2, ScalarType::UInt8},    {4, ScalarType::Int16},  {8, ScalarType::Int32},    {16, ScalarType::Float32},
    {64, ScalarType::Float64}, {256, ScalarType::Int8}, {512, ScalarType::UInt16}, {768, ScalarType::UInt32},
};

const char* unsupported_datatype_name(int code) {
  switch (code) {
    case 1: return "binary (1 bit)";
    case 32: return "complex64";
    case 128: return "RGB24";
    case 1024: return "int64";
    case 1280: return "uint64";
    case 1536: return "float128";
    case 1792: return "complex128";
    case 2048: return "complex256";
    case 2304: return "RGBA32";
    default: return nullptr;
  }
}

}  // namespace

Result<Volume> parse_nifti(ByteSource& src, std::string_view name, VolumeReadInfo& info) {
  info.format = VolumeFormat::Nifti;
  std::byte h[kHeaderBytes];
  {
    std::size_t got = 0;
    PARE_RETURN_IF_ERROR(src.read(h, kHeaderBytes, &got));
    if (got < 4) return error_at_byte(name, got, "file ends inside the NIfTI header (truncated)");
    const auto size_native = load_endian<std::int32_t>(h + kSizeofHdr, false);
    const auto size_swapped = load_endian<std::int32_t>(h + kSizeofHdr, true);
    if (size_native == 540 || size_swapped == 540)
      return error_in_file(name, "NIfTI-2 files are not supported (sizeof_hdr 540); convert to NIfTI-1",
                           ErrorCode::Unsupported);
    if (size_native != 348 && size_swapped != 348)
      return error_at_byte(name, kSizeofHdr,
                           "not a NIfTI-1 file: sizeof_hdr is " + std::to_string(size_native) + ", not 348");
    if (got < kHeaderBytes) return error_at_byte(name, got, "file ends inside the 348-byte NIfTI header (truncated)");
  }
  const bool swap = load_endian<std::int32_t>(h + kSizeofHdr, false) != 348;
  info.big_endian = (std::endian::native == std::endian::big) != swap;
  auto i16 = [&](std::size_t off) { return load_endian<std::int16_t>(h + off, swap); };
  auto f32 = [&](std::size_t off) { return double(load_endian<float>(h + off, swap)); };

  const char* magic = reinterpret_cast<const char*>(h + kMagic);
  if (std::memcmp(magic, "ni1\0", 4) == 0)
    return with_code(error_at_byte(name, kMagic, "a NIfTI .hdr/.img pair: only single-file .nii is supported"),
                     ErrorCode::Unsupported);
  if (std::memcmp(magic, "n+1\0", 4) != 0)
    return error_at_byte(
        name, kMagic,
        "bad magic " + quoted(std::string_view(magic, 4)) + " (expected \"n+1\"; Analyze 7.5 files are not supported)");

  // Dimensions: dim[0] is the rank; the first volume of a 4-D+ file is read.
  const int rank = i16(kDim);
  if (rank < 1 || rank > 7)
    return error_at_byte(name, kDim, "dim[0] is " + std::to_string(rank) + ", must be 1..7 (corrupt header)");
  Volume v;
  std::uint64_t extra = 1;
  for (int d = 1; d <= 7; ++d) {
    const int n = d <= rank ? i16(kDim + 2 * std::size_t(d)) : 1;
    if (n < 1)
      return error_at_byte(name, kDim + 2 * std::size_t(d),
                           "dim[" + std::to_string(d) + "] is " + std::to_string(n) + ", must be at least 1");
    if (d <= 3)
      v.dims[std::size_t(d - 1)] = std::uint64_t(n);
    else
      extra *= std::uint64_t(n);
  }
  if (extra > 1)
    add_note(info.warnings, "the file holds " + std::to_string(extra) + " volumes (dim[0] = " + std::to_string(rank) +
                                "); only the first is read");

  const int code = i16(kDatatype);
  bool known = false;
  for (const auto& e : kDatatypes)
    if (e.code == code) {
      v.type = e.type;
      known = true;
    }
  if (!known) {
    if (const char* what = unsupported_datatype_name(code))
      return with_code(error_at_byte(name, kDatatype, std::string("datatype ") + what + " is not supported"),
                       ErrorCode::Unsupported);
    return error_at_byte(name, kDatatype, "unknown datatype code " + std::to_string(code));
  }
  if (const int bitpix = i16(kBitpix); bitpix != int(8 * scalar_size(v.type)))
    add_note(info.warnings, "bitpix " + std::to_string(bitpix) + " does not match the datatype; the datatype is used");

  // Spatial units: NIfTI allows metres and microns; pare works in mm.
  double unit = 1.0;
  switch (std::to_integer<int>(h[kXyztUnits]) & 0x07) {
    case 1: unit = 1000.0; break;
    case 3: unit = 0.001; break;
    default: break;  // 2 = mm, 0 = unknown: taken as mm
  }

  double pix[4];
  for (int d = 0; d < 4; ++d) pix[d] = f32(kPixdim + 4 * std::size_t(d));
  for (int d = 1; d <= 3; ++d) {
    if (!std::isfinite(pix[d]))
      return error_at_byte(name, kPixdim + 4 * std::size_t(d), "pixdim[" + std::to_string(d) + "] is not finite");
    if (pix[d] == 0) {
      add_note(info.warnings, "pixdim[" + std::to_string(d) + "] is 0; taken as 1");
      pix[d] = 1;
    }
    pix[d] = std::fabs(pix[d]);
  }

  const int qform = i16(kQformCode), sform = i16(kSformCode);
  auto& a = v.affine;
  if (sform > 0) {
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) {
        const std::size_t off = kSrow + 16 * std::size_t(r) + 4 * std::size_t(c);
        const double x = f32(off);
        if (!std::isfinite(x)) return error_at_byte(name, off, "srow value is not finite");
        a[std::size_t(4 * r + c)] = x * unit;
      }
  } else if (qform > 0) {
    double b = f32(kQuatern), c = f32(kQuatern + 4), d = f32(kQuatern + 8);
    const double ox = f32(kQoffset), oy = f32(kQoffset + 4), oz = f32(kQoffset + 8);
    if (!std::isfinite(b) || !std::isfinite(c) || !std::isfinite(d) || !std::isfinite(ox) || !std::isfinite(oy) ||
        !std::isfinite(oz))
      return error_at_byte(name, kQuatern, "qform quaternion or offset is not finite");
    double aa = 1.0 - (b * b + c * c + d * d);
    if (aa < 1e-7) {
      // note: as nifti1_io does, a unit-length (b, c, d) is a 180-degree rotation; renormalise it.
      const double n = std::sqrt(b * b + c * c + d * d);
      if (n == 0) return error_at_byte(name, kQuatern, "degenerate qform quaternion");
      b /= n, c /= n, d /= n;
      aa = 0;
    }
    const double q0 = std::sqrt(aa);
    const double qfac = pix[0] < 0 ? -1.0 : 1.0;  // pixdim[0] 0 means 1, as the standard says
    const double R[9] = {
        q0 * q0 + b * b - c * c - d * d, 2 * (b * c - q0 * d), 2 * (b * d + q0 * c), 2 * (b * c + q0 * d),
        q0 * q0 + c * c - b * b - d * d, 2 * (c * d - q0 * b), 2 * (b * d - q0 * c), 2 * (c * d + q0 * b),
        q0 * q0 + d * d - c * c - b * b};
    const double scale[3] = {pix[1], pix[2], pix[3] * qfac};
    for (int r = 0; r < 3; ++r)
      for (int col = 0; col < 3; ++col) a[std::size_t(4 * r + col)] = R[3 * r + col] * scale[col] * unit;
    a[3] = ox * unit, a[7] = oy * unit, a[11] = oz * unit;
  } else {
    a = {pix[1] * unit, 0, 0, 0, 0, pix[2] * unit, 0, 0, 0, 0, pix[3] * unit, 0};
  }
  v.update_spacing();
  if (!(std::fabs(v.determinant()) > 0))
    return error_at_byte(name, sform > 0 ? kSrow : kQuatern, "the voxel-to-world transform is singular");

  double slope = f32(kSclSlope), inter = f32(kSclInter);
  if (!std::isfinite(slope) || slope == 0) slope = 1, inter = 0;
  if (!std::isfinite(inter)) inter = 0;
  v.slope = slope;
  v.intercept = inter;

  const double vox_offset = f32(kVoxOffset);
  if (!std::isfinite(vox_offset) || vox_offset < double(kHeaderBytes) || vox_offset > 1e15)
    return error_at_byte(name, kVoxOffset, "vox_offset " + std::to_string(vox_offset) + " is not a valid data offset");
  const auto data_at = std::uint64_t(vox_offset);
  if (data_at > kHeaderBytes) {
    PARE_RETURN_IF_ERROR(check_claim(src, data_at - kHeaderBytes, name, "the header extensions (vox_offset)"));
    PARE_RETURN_IF_ERROR(skip_bytes(src, data_at - kHeaderBytes, name, "the header extensions before vox_offset"));
  }
  PARE_RETURN_IF_ERROR(read_voxels(src, v, info.big_endian, name));
  info.data_bytes = v.data.size();
  return v;
}

}  // namespace pare::io::detail
