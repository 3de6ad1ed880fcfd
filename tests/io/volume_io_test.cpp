// Volume readers: NIfTI-1 (.nii, .nii.gz) and NRRD (attached and detached),
// with files drawn field by field here, and the hostile cases: malformed,
// truncated, huge claims and gzip bombs must fail (or stop) fast and clearly.
#include <gtest/gtest.h>
#include <zlib.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "io/io_test_util.h"
#include "pare/io/volume_io.h"

namespace pare::test {
namespace {

std::string gzip(std::string_view data, int level = 6) {
  z_stream z{};
  EXPECT_EQ(deflateInit2(&z, level, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY), Z_OK);
  std::string out(deflateBound(&z, uLong(data.size())) + 64, '\0');
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
  z.avail_in = uInt(data.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = uInt(out.size());
  EXPECT_EQ(deflate(&z, Z_FINISH), Z_STREAM_END);
  out.resize(z.total_out);
  deflateEnd(&z);
  return out;
}

// A NIfTI-1 header drawn field by field (offsets from nifti1.h).
class NiftiHeader {
 public:
  explicit NiftiHeader(bool big = false) : big_(big), h_(352, '\0') {
    put<std::int32_t>(0, 348);
    put<float>(108, 352.0f);  // vox_offset
    std::memcpy(h_.data() + 344, "n+1\0", 4);
    h_[123] = 2;  // mm
    pixdim(1, 1, 1);
  }
  template <typename T>
  NiftiHeader& put(std::size_t off, T v) {
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    if (big_ != (std::endian::native == std::endian::big))
      for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
    std::memcpy(h_.data() + off, b, sizeof(T));
    return *this;
  }
  NiftiHeader& dims(std::initializer_list<int> d) {
    put<std::int16_t>(40, std::int16_t(d.size()));
    int n = 1;
    for (int x : d) put<std::int16_t>(40 + 2 * std::size_t(n++), std::int16_t(x));
    return *this;
  }
  NiftiHeader& datatype(int code, int bitpix) {
    put<std::int16_t>(70, std::int16_t(code));
    return put<std::int16_t>(72, std::int16_t(bitpix));
  }
  NiftiHeader& pixdim(float x, float y, float z, float qfac = 1) {
    put<float>(76, qfac);
    put<float>(80, x);
    put<float>(84, y);
    return put<float>(88, z);
  }
  NiftiHeader& sform(const float m[12]) {
    put<std::int16_t>(254, 2);
    for (int i = 0; i < 12; ++i) put<float>(280 + 4 * std::size_t(i), m[i]);
    return *this;
  }
  NiftiHeader& qform(float b, float c, float d, float ox, float oy, float oz) {
    put<std::int16_t>(252, 1);
    put<float>(256, b).put<float>(260, c).put<float>(264, d);
    return put<float>(268, ox).put<float>(272, oy).put<float>(276, oz);
  }
  NiftiHeader& scale(float slope, float inter) { return put<float>(112, slope).put<float>(116, inter); }
  NiftiHeader& magic(const char* m) {
    std::memcpy(h_.data() + 344, m, 4);
    return *this;
  }
  std::string with(std::string_view data) const { return h_ + std::string(data); }

 private:
  bool big_;
  std::string h_;
};

template <typename T>
std::string pack(const std::vector<T>& v, bool big = false) {
  ByteWriter w(big);
  for (T x : v) w.put<T>(x);
  return w.str();
}

std::vector<std::uint8_t> ramp(std::size_t n) {
  std::vector<std::uint8_t> v(n);
  for (std::size_t i = 0; i < n; ++i) v[i] = std::uint8_t(i * 7 + 3);
  return v;
}

Result<Volume> read_mem(std::string_view bytes, io::VolumeFormat f = io::VolumeFormat::Nifti,
                        io::VolumeReadInfo* info = nullptr, std::string_view name = "head.nii") {
  return io::read_volume_from_memory(as_bytes(bytes), f, name, info);
}

TEST(NiftiRead, LittleEndianUint8WithSform) {
  const float m[12] = {-0.5f, 0, 0, 10, 0, 0.75f, 0, -20, 0, 0, 2, 30};
  const auto data = ramp(3 * 4 * 5);
  const std::string file =
      NiftiHeader().dims({3, 4, 5}).datatype(2, 8).pixdim(0.5f, 0.75f, 2).sform(m).with(pack(data));
  auto v = read_mem(file);
  ASSERT_TRUE(v.is_ok()) << v.status().message();
  EXPECT_EQ(v->dims, (std::array<std::uint64_t, 3>{3, 4, 5}));
  EXPECT_EQ(v->type, ScalarType::UInt8);
  for (int i = 0; i < 12; ++i) EXPECT_DOUBLE_EQ(v->affine[std::size_t(i)], m[i]);
  EXPECT_NEAR(v->spacing[0], 0.5, 1e-12);
  EXPECT_NEAR(v->spacing[2], 2.0, 1e-12);
  EXPECT_LT(v->determinant(), 0);
  EXPECT_EQ(v->value(2, 3, 4), double(data[2 + 3 * 3 + 4 * 12]));
}

TEST(NiftiRead, BigEndianInt16WithQformAndScaling) {
  std::vector<std::int16_t> data(2 * 3 * 2);
  for (std::size_t i = 0; i < data.size(); ++i) data[i] = std::int16_t(1000 - 300 * int(i));
  // 90 degrees about z: b = c = 0, d = sin(45 deg); qfac -1 flips k.
  const float d = float(std::sqrt(0.5));
  const std::string file = NiftiHeader(true)
                               .dims({2, 3, 2})
                               .datatype(4, 16)
                               .pixdim(2, 3, 4, -1)
                               .qform(0, 0, d, 1, 2, 3)
                               .scale(2, -5)
                               .with(pack(data, true));
  io::VolumeReadInfo info;
  auto v = read_mem(file, io::VolumeFormat::Unknown, &info);
  ASSERT_TRUE(v.is_ok()) << v.status().message();
  EXPECT_TRUE(info.big_endian);
  EXPECT_EQ(info.format, io::VolumeFormat::Nifti);
  const double expect[12] = {0, -3, 0, 1, 2, 0, 0, 2, 0, 0, -4, 3};
  for (int i = 0; i < 12; ++i) EXPECT_NEAR(v->affine[std::size_t(i)], expect[i], 1e-6) << i;
  EXPECT_EQ(v->slope, 2);
  EXPECT_EQ(v->intercept, -5);
  EXPECT_EQ(v->value(1, 2, 1), double(data[1 + 2 * 2 + 1 * 6]) * 2 - 5);
}

TEST(NiftiRead, EveryDatatype) {
  struct Case {
    int code, bits;
    ScalarType type;
  };
  for (const Case c :
       {Case{2, 8, ScalarType::UInt8}, Case{256, 8, ScalarType::Int8}, Case{4, 16, ScalarType::Int16},
        Case{512, 16, ScalarType::UInt16}, Case{8, 32, ScalarType::Int32}, Case{768, 32, ScalarType::UInt32},
        Case{16, 32, ScalarType::Float32}, Case{64, 64, ScalarType::Float64}}) {
    for (bool big : {false, true}) {
      ByteWriter w(big);
      for (int i = 0; i < 8; ++i) {
        const double x = double(i * 3 + (c.type == ScalarType::Int8 || c.type == ScalarType::Int16 ? -10 : 1));
        switch (c.type) {
          case ScalarType::Int8: w.put<std::int8_t>(std::int8_t(x)); break;
          case ScalarType::UInt8: w.put<std::uint8_t>(std::uint8_t(x)); break;
          case ScalarType::Int16: w.put<std::int16_t>(std::int16_t(x)); break;
          case ScalarType::UInt16: w.put<std::uint16_t>(std::uint16_t(x)); break;
          case ScalarType::Int32: w.put<std::int32_t>(std::int32_t(x)); break;
          case ScalarType::UInt32: w.put<std::uint32_t>(std::uint32_t(x)); break;
          case ScalarType::Float32: w.put<float>(float(x) + 0.25f); break;
          case ScalarType::Float64: w.put<double>(x + 0.125); break;
        }
      }
      auto v = read_mem(NiftiHeader(big).dims({2, 2, 2}).datatype(c.code, c.bits).with(w.str()));
      ASSERT_TRUE(v.is_ok()) << v.status().message();
      EXPECT_EQ(v->type, c.type);
      const double first = c.type == ScalarType::Int8 || c.type == ScalarType::Int16 ? -10 : 1;
      const double frac = c.type == ScalarType::Float32 ? 0.25 : c.type == ScalarType::Float64 ? 0.125 : 0;
      EXPECT_EQ(v->value(1, 1, 1), first + 21 + frac) << "code " << c.code << " big " << big;
    }
  }
}

TEST(NiftiRead, GzipFileAndMemory) {
  const auto data = ramp(6 * 5 * 4);
  const std::string plain = NiftiHeader().dims({6, 5, 4}).datatype(2, 8).with(pack(data));
  ScratchDir dir;
  write_file_bytes(dir.file("head.nii.gz"), gzip(plain));
  io::VolumeReadInfo info;
  auto v = io::read_volume(dir.file("head.nii.gz"), &info);
  ASSERT_TRUE(v.is_ok()) << v.status().message();
  EXPECT_TRUE(info.gzip);
  EXPECT_EQ(info.data_bytes, data.size());
  auto ref = read_mem(plain);
  ASSERT_TRUE(ref.is_ok());
  EXPECT_EQ(v->data, ref->data);
  auto m = read_mem(gzip(plain), io::VolumeFormat::Unknown);
  ASSERT_TRUE(m.is_ok()) << m.status().message();
  EXPECT_EQ(m->data, ref->data);
  // Raw .nii through the file reader too.
  write_file_bytes(dir.file("head.nii"), plain);
  auto f = io::read_volume(dir.file("head.nii"));
  ASSERT_TRUE(f.is_ok()) << f.status().message();
  EXPECT_EQ(f->data, ref->data);
}

TEST(NiftiRead, FourDimensionsReadsTheFirstVolumeWithAWarning) {
  const auto data = ramp(2 * 2 * 2 * 3);
  io::VolumeReadInfo info;
  auto v = read_mem(NiftiHeader().dims({2, 2, 2, 3}).datatype(2, 8).with(pack(data)), io::VolumeFormat::Nifti, &info);
  ASSERT_TRUE(v.is_ok()) << v.status().message();
  EXPECT_EQ(v->data.size(), 8u);
  EXPECT_NE(info.warnings.find("only the first"), std::string::npos) << info.warnings;
}

TEST(NiftiRead, MalformedHeadersAreLocatedErrors) {
  const std::string good = NiftiHeader().dims({2, 2, 2}).datatype(2, 8).with(std::string(8, '\1'));
  {
    std::string bad = good;
    bad[0] = 7;
    auto v = read_mem(bad);
    EXPECT_TRUE(is_located_error(v.status(), "head.nii"));
    EXPECT_TRUE(at_byte(v.status(), 0)) << v.status().message();
  }
  {
    auto v = read_mem(std::string_view(good).substr(0, 100));
    EXPECT_TRUE(is_located_error(v.status(), "head.nii"));
    EXPECT_NE(v.status().message().find("truncated"), std::string::npos) << v.status().message();
  }
  {
    auto v = read_mem(NiftiHeader().dims({2, 2, 2}).datatype(2, 8).magic("abcd").with(std::string(8, '\1')));
    EXPECT_TRUE(at_byte(v.status(), 344)) << v.status().message();
  }
  {
    auto v = read_mem(NiftiHeader().dims({2, 2, 2}).datatype(2, 8).magic("ni1").with(std::string(8, '\1')));
    EXPECT_EQ(v.status().code(), ErrorCode::Unsupported) << v.status().message();
  }
  {
    auto v = read_mem(NiftiHeader().dims({2, 2, 2}).datatype(32, 64).with(std::string(64, '\1')));
    EXPECT_EQ(v.status().code(), ErrorCode::Unsupported);
    EXPECT_NE(v.status().message().find("complex64"), std::string::npos) << v.status().message();
  }
  {
    auto v = read_mem(NiftiHeader().dims({2, 0, 2}).datatype(2, 8).with(std::string(8, '\1')));
    EXPECT_TRUE(at_byte(v.status(), 44)) << v.status().message();
  }
  {
    const float m[12] = {NAN, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0};
    auto v = read_mem(NiftiHeader().dims({2, 2, 2}).datatype(2, 8).sform(m).with(std::string(8, '\1')));
    EXPECT_TRUE(at_byte(v.status(), 280)) << v.status().message();
  }
  {
    auto v = read_mem(NiftiHeader().dims({2, 2, 2}).datatype(2, 8).put<float>(108, 100.0f).with(std::string(8, '\1')));
    EXPECT_TRUE(at_byte(v.status(), 108)) << v.status().message();
  }
  EXPECT_EQ(read_mem("").status().code(), ErrorCode::InvalidInput);
}

TEST(NiftiRead, TruncatedDataNamesTheOffset) {
  auto v = read_mem(NiftiHeader().dims({10, 10, 10}).datatype(2, 8).with(std::string(500, '\1')));
  EXPECT_TRUE(is_located_error(v.status(), "head.nii"));
  EXPECT_TRUE(at_byte(v.status(), 352)) << v.status().message();
  ScratchDir dir;
  write_file_bytes(dir.file("cut.nii.gz"),
                   gzip(NiftiHeader().dims({10, 10, 10}).datatype(2, 8).with(std::string(500, '\1'))));
  auto g = io::read_volume(dir.file("cut.nii.gz"));
  EXPECT_EQ(g.status().code(), ErrorCode::InvalidInput);
  EXPECT_NE(g.status().message().find("truncated"), std::string::npos) << g.status().message();
  // A gzip stream cut in the middle.
  const std::string z = gzip(NiftiHeader().dims({40, 40, 40}).datatype(2, 8).with(pack(ramp(64000))));
  auto c = read_mem(std::string_view(z).substr(0, z.size() / 2));
  EXPECT_EQ(c.status().code(), ErrorCode::InvalidInput);
  EXPECT_NE(c.status().message().find("gzip data ends early"), std::string::npos) << c.status().message();
  // Corrupt deflate data.
  std::string bad = z;
  for (std::size_t i = 20; i < 60 && i < bad.size(); ++i) bad[i] = char(0xff);
  EXPECT_EQ(read_mem(bad).status().code(), ErrorCode::InvalidInput);
}

TEST(NiftiRead, HugeClaimsFailFastWithoutAllocating) {
  const auto t0 = std::chrono::steady_clock::now();
  AllocationWatch watch;
  // 30000^3 int16 = 54 TB claimed by a 1 KB file.
  const std::string huge = NiftiHeader().dims({30000, 30000, 30000}).datatype(4, 16).with(std::string(600, '\0'));
  auto v = read_mem(huge);
  EXPECT_TRUE(is_located_error(v.status(), "head.nii"));
  EXPECT_NE(v.status().message().find("claims"), std::string::npos) << v.status().message();
  // The same through gzip: deflate cannot expand 1 KB to that.
  auto g = read_mem(gzip(huge));
  EXPECT_EQ(g.status().code(), ErrorCode::InvalidInput);
  EXPECT_NE(g.status().message().find("expand to at most"), std::string::npos) << g.status().message();
  // Overflowing products.
  auto o = read_mem(NiftiHeader().dims({32767, 32767, 32767, 32767, 32767}).datatype(64, 64).with(""));
  EXPECT_EQ(o.status().code(), ErrorCode::InvalidInput);
  EXPECT_LT(watch.largest(), std::size_t(1) << 20);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 1.0);
}

TEST(NiftiRead, GzipBombIsCutOffAtTheHeadersSize) {
  // 64^3 voxels announced; the stream inflates to 16 MiB of zeros after them.
  std::string plain = NiftiHeader().dims({64, 64, 64}).datatype(2, 8).with(std::string(64 * 64 * 64, '\2'));
  plain.resize(plain.size() + (std::size_t(16) << 20), '\0');
  const std::string bomb = gzip(plain, 1);
  plain = std::string();
  ASSERT_LT(bomb.size(), std::size_t(1) << 20);
  ScratchDir dir;
  write_file_bytes(dir.file("bomb.nii.gz"), bomb);
  const auto t0 = std::chrono::steady_clock::now();
  std::size_t largest = 0;
  {
    AllocationWatch watch;
    auto v = io::read_volume(dir.file("bomb.nii.gz"));
    ASSERT_TRUE(v.is_ok()) << v.status().message();
    EXPECT_EQ(v->data.size(), std::size_t(64 * 64 * 64));
    largest = watch.largest();
  }
  EXPECT_LE(largest, std::size_t(64 * 64 * 64));
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 0.5);
}

// ---- NRRD ----------------------------------------------------------------

TEST(NrrdRead, AttachedRawLpsIsConvertedToRas) {
  std::vector<std::int16_t> data(3 * 2 * 2);
  for (std::size_t i = 0; i < data.size(); ++i) data[i] = std::int16_t(i * 100 - 500);
  const std::string file =
      "NRRD0004\n# a comment\ntype: short\ndimension: 3\nspace: left-posterior-superior\nsizes: 3 2 2\n"
      "space directions: (0.5,0,0) (0,0.6,0) (0,0,1.5)\nspace origin: (10,20,30)\nkinds: domain domain domain\n"
      "endian: little\nencoding: raw\nmodality:=CT\n\n" +
      pack(data);
  auto v = read_mem(file, io::VolumeFormat::Unknown, nullptr, "ct.nrrd");
  ASSERT_TRUE(v.is_ok()) << v.status().message();
  const double expect[12] = {-0.5, 0, 0, -10, 0, -0.6, 0, -20, 0, 0, 1.5, 30};
  for (int i = 0; i < 12; ++i) EXPECT_NEAR(v->affine[std::size_t(i)], expect[i], 1e-12) << i;
  EXPECT_EQ(v->value(2, 1, 1), double(data[2 + 3 + 6]));
  EXPECT_NEAR(v->spacing[1], 0.6, 1e-12);
}

TEST(NrrdRead, AttachedGzipBigEndianFloat) {
  std::vector<float> data(4 * 3 * 2);
  for (std::size_t i = 0; i < data.size(); ++i) data[i] = float(i) * 0.5f;
  const std::string file =
      "NRRD0005\ntype: float\ndimension: 3\nsizes: 4 3 2\nspacings: 1.2 1.3 2.5\nendian: big\n"
      "encoding: gzip\n\n" +
      gzip(pack(data, true));
  io::VolumeReadInfo info;
  auto v = read_mem(file, io::VolumeFormat::Nrrd, &info, "vol.nrrd");
  ASSERT_TRUE(v.is_ok()) << v.status().message();
  EXPECT_TRUE(info.gzip);
  EXPECT_EQ(v->value(3, 2, 1), 23 * 0.5);
  EXPECT_DOUBLE_EQ(v->affine[10], 2.5);
}

TEST(NrrdRead, DetachedHeaderWithSkips) {
  ScratchDir dir;
  const auto data = ramp(5 * 4 * 3);
  // note: built in steps; GCC 12's -Warray-bounds misreads the inlined
  // operator+ chain here (a false positive that -Werror would make fatal).
  std::string raw = "a header line\nanother\n";
  raw.append(7, 'x');
  raw += pack(data);
  write_file_bytes(dir.file("vol.raw"), raw);
  write_file_bytes(dir.file("vol.nhdr"),
                   "NRRD0004\r\ntype: uint8\r\ndimension: 3\r\nsizes: 5 4 3\r\nencoding: raw\r\n"
                   "line skip: 2\r\nbyte skip: 7\r\ndata file: vol.raw\r\n");
  auto v = io::read_volume(dir.file("vol.nhdr"));
  ASSERT_TRUE(v.is_ok()) << v.status().message();
  EXPECT_EQ(v->data, [&] {
    std::vector<std::byte> b(data.size());
    std::memcpy(b.data(), data.data(), data.size());
    return b;
  }());
  // byte skip -1: the data is the file's last bytes.
  write_file_bytes(dir.file("tail.nhdr"),
                   "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 5 4 3\nencoding: raw\n"
                   "byte skip: -1\ndata file: vol.raw\n");
  auto t = io::read_volume(dir.file("tail.nhdr"));
  ASSERT_TRUE(t.is_ok()) << t.status().message();
  EXPECT_EQ(t->data, v->data);
  // The data file is missing: the OS error names it.
  write_file_bytes(dir.file("gone.nhdr"),
                   "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 5 4 3\nencoding: raw\n"
                   "data file: nothere.raw\n");
  auto g = io::read_volume(dir.file("gone.nhdr"));
  EXPECT_EQ(g.status().code(), ErrorCode::IoError);
  EXPECT_NE(g.status().message().find("nothere.raw"), std::string::npos) << g.status().message();
  // From memory there is no directory to look in.
  auto m = read_mem(read_file_bytes(dir.file("vol.nhdr")), io::VolumeFormat::Nrrd, nullptr, "vol.nhdr");
  EXPECT_EQ(m.status().code(), ErrorCode::Unsupported);
}

TEST(NrrdRead, AsciiEncoding) {
  auto v = read_mem("NRRD0004\ntype: double\ndimension: 3\nsizes: 2 2 1\nencoding: ascii\n\n1.5 2\n-3 4e2\n",
                    io::VolumeFormat::Nrrd, nullptr, "t.nrrd");
  ASSERT_TRUE(v.is_ok()) << v.status().message();
  EXPECT_EQ(v->value(1, 1, 0), 400.0);
  EXPECT_EQ(v->value(0, 1, 0), -3.0);
  auto short_text = read_mem("NRRD0004\ntype: double\ndimension: 3\nsizes: 2 2 1\nencoding: ascii\n\n1.5 2\n-3\n",
                             io::VolumeFormat::Nrrd, nullptr, "t.nrrd");
  EXPECT_EQ(short_text.status().code(), ErrorCode::InvalidInput);
}

TEST(NrrdRead, MalformedHeadersNameTheLine) {
  const std::string name = "bad.nrrd";
  auto r = [&](const std::string& s) { return read_mem(s, io::VolumeFormat::Nrrd, nullptr, name).status(); };
  EXPECT_TRUE(at_line(r("NRRD0004\ntype: uchar\ndimension 3\n\n"), name, 3))
      << r("NRRD0004\ntype: uchar\ndimension 3\n\n").message();
  EXPECT_TRUE(at_line(r("NRRD0004\ntype: quaternion\n\n"), name, 2));
  EXPECT_TRUE(at_line(r("NRRD0004\ntype: uchar\ndimension: 3\nsizes: 3 -2 1\n\n"), name, 4));
  EXPECT_TRUE(at_line(
      r("NRRD0004\ntype: uchar\ndimension: 3\nsizes: 3 2 1\nspace directions: (1,0) (0,1,0) (0,0,1)\n\n"), name, 5));
  EXPECT_TRUE(at_line(r("NRRD9\n\n"), name, 1));
  EXPECT_EQ(r("NRRD0004\ntype: uchar\nencoding: bzip2\n\n").code(), ErrorCode::Unsupported);
  EXPECT_EQ(r("NRRD0004\ntype: uchar\ndimension: 4\n\n").code(), ErrorCode::Unsupported);
  EXPECT_EQ(r("NRRD0004\ntype: long long\n\n").code(), ErrorCode::Unsupported);
  EXPECT_NE(r("NRRD0004\ntype: uchar\ndimension: 3\n\n").message().find("sizes"), std::string::npos);
  EXPECT_NE(r("NRRD0004\ntype: short\ndimension: 3\nsizes: 1 1 1\n\nab").message().find("endian"), std::string::npos);
  const Status t = r("NRRD0004\ntype: uchar\ndimension: 3\nsizes: 10 10 10\nencoding: raw\n\n" + std::string(10, 'a'));
  EXPECT_TRUE(is_located_error(t, name));
  EXPECT_NE(t.message().find("truncated"), std::string::npos) << t.message();
  AllocationWatch watch;
  const Status h =
      r("NRRD0004\ntype: double\ndimension: 3\nsizes: 100000 100000 100000\nencoding: gzip\nendian: little\n\n" +
        gzip("tiny"));
  EXPECT_NE(h.message().find("expand to at most"), std::string::npos) << h.message();
  EXPECT_LT(watch.largest(), std::size_t(1) << 20);
}

TEST(VolumeFormat, ByExtension) {
  EXPECT_EQ(io::volume_format_from_path("a/b/HEAD.NII.GZ"), io::VolumeFormat::Nifti);
  EXPECT_EQ(io::volume_format_from_path("x.nii"), io::VolumeFormat::Nifti);
  EXPECT_EQ(io::volume_format_from_path("x.nhdr"), io::VolumeFormat::Nrrd);
  EXPECT_EQ(io::volume_format_from_path("x.nrrd"), io::VolumeFormat::Nrrd);
  EXPECT_FALSE(io::is_volume_path("x.ply"));
  EXPECT_FALSE(io::is_volume_path("x.gz"));
  EXPECT_EQ(read_mem("solid x\n", io::VolumeFormat::Unknown).status().code(), ErrorCode::Unsupported);
}

TEST(VolumeRead, RealHeadVolume) {
  const std::string path = "/usr/share/mricron/templates/ch2.nii.gz";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "mricron-data is not installed";
  io::VolumeReadInfo info;
  auto v = io::read_volume(path, &info);
  ASSERT_TRUE(v.is_ok()) << v.status().message();
  EXPECT_EQ(v->dims, (std::array<std::uint64_t, 3>{181, 217, 181}));
  EXPECT_EQ(v->type, ScalarType::UInt8);
  EXPECT_DOUBLE_EQ(v->affine[3], -90);
  EXPECT_DOUBLE_EQ(v->affine[7], -125);
  EXPECT_DOUBLE_EQ(v->affine[11], -71);
  EXPECT_TRUE(info.gzip);
}

}  // namespace
}  // namespace pare::test
