// Malformed, truncated and hostile input: every reader must return an
// InvalidInput whose message names the file and the byte offset or line, must
// never crash, and must never let a header count turn into a big allocation.
#include <gtest/gtest.h>

#include <random>

#include "common/shapes.h"
#include "io/io_test_util.h"
#include "pare/io/mesh_io.h"

using namespace pare;
using test::ByteWriter;

namespace {

constexpr std::string_view kName = "hostile.bin";

Status read_error(std::string_view bytes, io::Format f) {
  auto r = test::read_bytes(bytes, f, nullptr, kName);
  if (r) return Status::ok();
  return r.status();
}

// The error for `bytes`, checked against the contract; empty on success.
::testing::AssertionResult fails_located(std::string_view bytes, io::Format f, Status* out = nullptr) {
  const Status s = read_error(bytes, f);
  if (out) *out = s;
  return test::is_located_error(s, kName);
}

const std::string kPlyHead3 =
    "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n";

std::string tetra_binary_ply(bool big, bool generic_faces, bool vertex_list) {
  ByteWriter w(big);
  w.text(std::string("ply\nformat ") + (big ? "binary_big_endian" : "binary_little_endian") +
         " 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n" +
         (vertex_list ? "property list uchar int extra\n" : "") + "property uchar red\n" +
         "property uchar green\nproperty uchar blue\nelement face 4\n" +
         (generic_faces ? "property list ushort short vertex_indices\nproperty float q\n"
                        : "property list uchar int vertex_indices\n") +
         "end_header\n");
  const float p[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
  for (int v = 0; v < 4; ++v) {
    w.put(p[3 * v]).put(p[3 * v + 1]).put(p[3 * v + 2]);
    if (vertex_list) w.put(std::uint8_t{1}).put(std::int32_t{v});
    w.put(std::uint8_t(10 * v)).put(std::uint8_t(20)).put(std::uint8_t(30));
  }
  const int t[] = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
  for (int f = 0; f < 4; ++f) {
    if (generic_faces) {
      w.put(std::uint16_t{3});
      for (int k = 0; k < 3; ++k) w.put(static_cast<std::int16_t>(t[3 * f + k]));
      w.put(0.5f);
    } else {
      w.put(std::uint8_t{3});
      for (int k = 0; k < 3; ++k) w.put(static_cast<std::int32_t>(t[3 * f + k]));
    }
  }
  return w.str();
}

io::WriteOptions opts(io::Encoding e) {
  io::WriteOptions o;
  o.encoding = e;
  return o;
}

std::string encoded(const Mesh& m, io::Format f, io::Encoding e) {
  auto s = io::encode_mesh(m, f, opts(e));
  EXPECT_TRUE(s) << s.status().message();
  return s ? *s : std::string();
}

}  // namespace

// ---- empty and garbage ---------------------------------------------------

TEST(Hostile, EmptyInputIsAnErrorAtByteZeroForEveryFormat) {
  for (io::Format f : {io::Format::Ply, io::Format::Stl, io::Format::Obj, io::Format::Unknown}) {
    Status s;
    EXPECT_TRUE(fails_located("", f, &s)) << int(f);
    EXPECT_TRUE(test::at_byte(s, 0)) << s.message();
  }
}

TEST(Hostile, RandomBytesFailCleanlyAsEveryFormat) {
  std::mt19937 rng(1234);
  for (int i = 0; i < 200; ++i) {
    std::string junk(1 + rng() % 300, '\0');
    for (char& c : junk) c = static_cast<char>(rng());
    for (io::Format f : {io::Format::Ply, io::Format::Stl, io::Format::Obj})
      EXPECT_TRUE(fails_located(junk, f)) << "format " << int(f) << " case " << i;
  }
}

TEST(Hostile, GarbagePlyHeadersFailOnTheirLine) {
  struct Case {
    std::string text;
    std::size_t line;
  };
  const std::string v = "element vertex 1\nproperty float x\nproperty float y\nproperty float z\n";
  const Case cases[] = {
      {"plyx\nformat ascii 1.0\nend_header\n", 1},
      {"ply\nformat ascii 2.0\nend_header\n", 2},
      {"ply\nformat binary_middle_endian 1.0\nend_header\n", 2},
      {"ply\nformat ascii\nend_header\n", 2},
      {"ply\nformat ascii 1.0\nformat ascii 1.0\nend_header\n", 3},
      {"ply\nformat ascii 1.0\nelement vertex -1\nend_header\n", 3},
      {"ply\nformat ascii 1.0\nelement vertex 1e9\nend_header\n", 3},
      {"ply\nformat ascii 1.0\nelement vertex\nend_header\n", 3},
      {"ply\nformat ascii 1.0\nelement vertex 99999999999999999999999\nend_header\n", 3},
      {"ply\nformat ascii 1.0\nproperty float x\nend_header\n", 3},
      {"ply\nformat ascii 1.0\n" + v + "property float x\nend_header\n", 7},
      {"ply\nformat ascii 1.0\n" + v + "property float128 w\nend_header\n", 7},
      {"ply\nformat ascii 1.0\n" + v + "property list float int w\nend_header\n", 7},
      {"ply\nformat ascii 1.0\n" + v + "property list uchar\nend_header\n", 7},
      {"ply\nformat ascii 1.0\n" + v + "element vertex 1\nend_header\n", 7},
      {"ply\nformat ascii 1.0\n" + v + "end_header junk\n", 7},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n0 0\n", 3},
      {"ply\nformat ascii 1.0\n" + v + "element face 1\nproperty list uchar int corners\nend_header\n" +
           "0 0 0\n3 0 0 0\n",
       7},
      {"ply\nformat ascii 1.0\n" + v + "element face 1\nproperty list uchar float vertex_indices\nend_header\n" +
           "0 0 0\n3 0 0 0\n",
       7},
      {"ply\n" + v + "end_header\n0 0 0\n", 6},  // no format line
      {"ply\nformat ascii 1.0\n" + v, 6},        // ends inside the header
      {"ply\n", 1},
  };
  for (const Case& c : cases) {
    Status s;
    EXPECT_TRUE(fails_located(c.text, io::Format::Ply, &s)) << c.text;
    EXPECT_TRUE(test::at_line(s, kName, c.line)) << "expected line " << c.line << ": " << s.message();
  }
}

// ---- header counts -------------------------------------------------------

TEST(Hostile, HugePlyElementCountsAreRefusedBeforeAnyAllocation) {
  const std::string tail = "property float x\nproperty float y\nproperty float z\nend_header\n";
  const std::string cases[] = {
      "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\n" + tail + std::string(24, '\0'),
      "ply\nformat binary_big_endian 1.0\nelement vertex 18446744073709551615\n" + tail + std::string(24, '\0'),
      "ply\nformat ascii 1.0\nelement vertex 4000000000\n" + tail + "0 0 0\n0 0 0\n",
      "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
      "property float z\nelement face 4294967295\nproperty list uchar int vertex_indices\nend_header\n" +
          std::string(40, '\0'),
      "ply\nformat binary_little_endian 1.0\nelement blob 18446744073709551615\nproperty uchar b\n"
      "element vertex 0\n" +
          tail + std::string(8, '\0'),
      "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 3000000000\nproperty list uint uint vertex_indices\nend_header\n0 0 0\n3 0 0 0\n",
  };
  for (const std::string& c : cases) {
    test::AllocationWatch watch;
    Status s;
    EXPECT_TRUE(fails_located(c, io::Format::Ply, &s)) << c;
    EXPECT_NE(s.message().find("header declares"), std::string::npos) << s.message();
    EXPECT_LT(watch.largest(), 64u * 1024) << s.message();
  }
}

TEST(Hostile, HugeListCountsInABodyAreTruncationNotAllocation) {
  // uint list count 0xFFFFFFF0 in a 20-byte body, binary and ASCII.
  ByteWriter w(false);
  w.text(kPlyHead3.substr(0, 4) +
         "format binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
         "element face 1\nproperty list uint uint vertex_indices\nend_header\n");
  for (int i = 0; i < 9; ++i) w.put(0.0f);
  w.put(std::uint32_t{0xFFFFFFF0u}).put(std::uint32_t{0}).put(std::uint32_t{1}).put(std::uint32_t{2});
  const std::string ascii = kPlyHead3 +
                            "element face 1\nproperty list uint uint vertex_indices\nend_header\n"
                            "0 0 0\n1 0 0\n0 1 0\n4294967295 0 1 2\n";
  for (const std::string& c : {w.str(), ascii}) {
    test::AllocationWatch watch;
    Status s;
    EXPECT_TRUE(fails_located(c, io::Format::Ply, &s));
    EXPECT_LT(watch.largest(), 64u * 1024) << s.message();
  }
}

TEST(Hostile, HugeBinaryStlCountIsASizeMismatchNotAnAllocation) {
  ByteWriter w(false);
  w.text(std::string(80, 'x')).put(std::uint32_t{0xFFFFFFFFu});
  w.text(std::string(50, '\0'));
  test::AllocationWatch watch;
  Status s;
  EXPECT_TRUE(fails_located(w.str(), io::Format::Stl, &s));
  EXPECT_NE(s.message().find("4294967295 triangles"), std::string::npos) << s.message();
  EXPECT_LT(watch.largest(), 64u * 1024);
}

// ---- indices -------------------------------------------------------------

TEST(Hostile, PlyIndexOutOfRangeNamesTheFaceAndItsByte) {
  for (bool generic : {false, true}) {
    for (bool big : {false, true}) {
      std::string f = tetra_binary_ply(big, generic, false);
      // The last face's last index, set to 4 (one past the end) or -1.
      for (std::int32_t bad : {4, -1}) {
        std::string g = f;
        std::size_t at;
        ByteWriter w(big);
        if (generic) {
          at = g.size() - 4 - 2;
          w.put(static_cast<std::int16_t>(bad));
        } else {
          at = g.size() - 4;
          w.put(bad);
        }
        g.replace(at, w.size(), w.str());
        Status s;
        EXPECT_TRUE(fails_located(g, io::Format::Ply, &s));
        EXPECT_TRUE(test::at_byte(s, at)) << "expected byte " << at << ": " << s.message();
        EXPECT_NE(s.message().find("face 3: vertex index " + std::to_string(bad) + " out of range"), std::string::npos)
            << s.message();
      }
    }
  }
  Status s;
  EXPECT_TRUE(fails_located(kPlyHead3 + "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
                                        "0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n",
                            io::Format::Ply, &s));
  EXPECT_TRUE(test::at_line(s, kName, 13)) << s.message();
}

TEST(Hostile, ObjBadIndicesFailOnTheirLine) {
  const std::string v = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  const std::string cases[] = {"f 1 2 4\n",
                               "f 1 2 -4\n",
                               "f 0 1 2\n",
                               "f 1 2 3.5\n",
                               "f 1/1 2/1 3/1\n",
                               "f 1//2 2//2 3//2\n",
                               "f 1/2/3/4 2 3\n",
                               "f a b c\n",
                               "f 1/ 2/1/ 3\n",
                               "f\n",
                               "f 1 2 99999999999999999999\n"};
  for (const std::string& c : cases) {
    Status s;
    EXPECT_TRUE(fails_located(v + c, io::Format::Obj, &s)) << c;
    EXPECT_TRUE(test::at_line(s, kName, 4)) << c << ": " << s.message();
  }
}

// ---- coordinates ---------------------------------------------------------

TEST(Hostile, NonFiniteCoordinatesAreRefusedWherTheyAre) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  for (float bad : {nan, inf, -inf}) {
    // Binary PLY: vertex 2's y.
    std::string ply = tetra_binary_ply(false, false, false);
    const std::size_t body = ply.find("end_header\n") + 11;
    const std::size_t at = body + 2 * 15;
    ByteWriter w(false);
    w.put(bad);
    ply.replace(at + 4, 4, w.str());
    Status s;
    EXPECT_TRUE(fails_located(ply, io::Format::Ply, &s));
    EXPECT_TRUE(test::at_byte(s, at)) << s.message();
    EXPECT_NE(s.message().find("vertex 2"), std::string::npos) << s.message();

    // Binary STL: triangle 1, corner 2.
    Mesh m = test::icosphere(1);
    std::string stl = encoded(m, io::Format::Stl, io::Encoding::Binary);
    const std::size_t corner = 84 + 50 * 1 + 12 + 12 * 2;
    stl.replace(corner + 8, 4, w.str());
    EXPECT_TRUE(fails_located(stl, io::Format::Stl, &s));
    EXPECT_TRUE(test::at_byte(s, corner)) << s.message();
  }
  // Double coordinates that are finite but do not fit in a float.
  ByteWriter d(false);
  d.text(
      "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty double x\nproperty double y\n"
      "property double z\nend_header\n");
  d.put(0.0).put(1e300).put(0.0);
  Status s;
  EXPECT_TRUE(fails_located(d.str(), io::Format::Ply, &s));
  EXPECT_NE(s.message().find("does not fit in a float"), std::string::npos) << s.message();

  // Text formats: nan, inf and out-of-float-range tokens.
  for (const char* tok : {"nan", "inf", "-inf", "1e39", "-3.5e38"}) {
    const std::string t = tok;
    EXPECT_TRUE(fails_located(kPlyHead3 + "end_header\n0 0 0\n0 " + t + " 0\n0 0 0\n", io::Format::Ply, &s)) << t;
    EXPECT_TRUE(test::at_line(s, kName, 9)) << s.message();
    EXPECT_TRUE(fails_located("v 0 0 0\nv 0 0 " + t + "\n", io::Format::Obj, &s)) << t;
    EXPECT_TRUE(test::at_line(s, kName, 2)) << s.message();
    EXPECT_TRUE(fails_located("solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex " + t +
                                  " 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid s\n",
                              io::Format::Stl, &s))
        << t;
    EXPECT_TRUE(test::at_line(s, kName, 5)) << s.message();
  }
}

// Regression: std::from_chars reports underflow as out of range, so a value
// like 1e-50 in a float slot made the whole file fail as a "bad number".
TEST(Hostile, TinyValuesUnderflowToZeroInsteadOfFailingTheFile) {
  auto obj = test::read_bytes("v 1e-50 -1e-50 2\nv 1 0 0\nv 0 1 0\nvn 1e-60 0 1\nf 1//1 2//1 3//1\n", io::Format::Obj);
  ASSERT_TRUE(obj) << obj.status().message();
  EXPECT_EQ(obj->positions[0], 0.0f);
  EXPECT_TRUE(std::signbit(obj->positions[1]));
  auto ply = test::read_bytes(kPlyHead3 + "property double q\nend_header\n1e-50 0 0 1e-400\n0 0 0 0\n0 0 0 0\n",
                              io::Format::Ply);
  ASSERT_TRUE(ply) << ply.status().message();
  EXPECT_EQ(ply->positions[0], 0.0f);
  auto stl = test::read_bytes(
      "solid s\nfacet normal 1e-99 0 1\nouter loop\nvertex 0 0 0\nvertex 1 1e-46 0\nvertex 0 1 0\nendloop\n"
      "endfacet\nendsolid s\n",
      io::Format::Stl);
  ASSERT_TRUE(stl) << stl.status().message();
  EXPECT_EQ(stl->positions[4], 0.0f);
}

// ---- truncation ----------------------------------------------------------

TEST(Hostile, EveryPrefixOfABinaryPlyFailsWithALocatedError) {
  for (bool big : {false, true})
    for (bool generic : {false, true})
      for (bool vlist : {false, true}) {
        const std::string f = tetra_binary_ply(big, generic, vlist);
        ASSERT_TRUE(test::read_bytes(f, io::Format::Ply)) << "the untruncated file must read";
        const std::size_t body = f.find("end_header\n") + 11;
        for (std::size_t n = 1; n < f.size(); ++n) {
          Status s;
          ASSERT_TRUE(fails_located(f.substr(0, n), io::Format::Ply, &s)) << "prefix " << n;
          // In the body the error points at the end of what is there.
          if (n > body) {
            EXPECT_NE(s.message().find(": byte "), std::string::npos) << "prefix " << n << ": " << s.message();
          }
        }
      }
}

TEST(Hostile, EveryPrefixOfABinaryStlFailsWithALocatedError) {
  const std::string f = encoded(test::icosphere(0), io::Format::Stl, io::Encoding::Binary);
  for (std::size_t n = 1; n < f.size(); ++n) {
    Status s;
    ASSERT_TRUE(fails_located(f.substr(0, n), io::Format::Stl, &s)) << "prefix " << n;
  }
}

TEST(Hostile, TruncatedBinaryStlNamesTheSizeItExpected) {
  std::string f = encoded(test::icosphere(1), io::Format::Stl, io::Encoding::Binary);
  f.resize(f.size() - 7);
  Status s;
  EXPECT_TRUE(fails_located(f, io::Format::Stl, &s));
  EXPECT_TRUE(test::at_byte(s, f.size())) << s.message();
}

TEST(Hostile, PrefixesOfTextFilesReadOrFailCleanly) {
  const Mesh m = test::with_all_attribute_kinds(test::icosphere(0));
  struct Src {
    io::Format f;
    io::Encoding e;
  };
  for (Src src : {Src{io::Format::Ply, io::Encoding::Ascii}, Src{io::Format::Stl, io::Encoding::Ascii},
                  Src{io::Format::Obj, io::Encoding::Ascii}}) {
    const std::string f = encoded(m, src.f, src.e);
    // PLY and STL need every record, so a cut before the last line must fail;
    // an OBJ cut at a line end is a valid OBJ.
    const std::size_t last_line = f.rfind('\n', f.size() - 2) + 1;
    for (std::size_t n = 1; n < f.size(); ++n) {
      auto r = test::read_bytes(f.substr(0, n), src.f, nullptr, kName);
      if (r) {
        EXPECT_TRUE(test::well_formed(*r)) << "prefix " << n;
        EXPECT_TRUE(src.f == io::Format::Obj || n >= last_line) << "prefix " << n << " of " << f.size() << " read";
      } else {
        ASSERT_TRUE(test::is_located_error(r.status(), kName)) << "prefix " << n;
      }
    }
  }
}

// ---- other malformed text ------------------------------------------------

TEST(Hostile, MalformedAsciiStlFailsOnTheLine) {
  const std::string facet =
      "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\n";
  struct Case {
    std::string text;
    std::size_t line;
  };
  const Case cases[] = {
      {"solid s\n" + facet, 9},                        // no endsolid
      {"solid s\nfacet normal 0 0\nouter loop\n", 3},  // normal with two numbers
      {"solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0\nvertex", 5},
      {"solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 x\n", 5},
      {"solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nbogus\n", 5},
      {"solid s\nfacet normal 0 0 1\ninner loop\n", 3},
      {"solid s\nendsolid s\nfacet\n", 3},
      {"solid s\n" + facet + "endsolid s\ngarbage\n", 10},
  };
  for (const Case& c : cases) {
    Status s;
    EXPECT_TRUE(fails_located(c.text, io::Format::Stl, &s)) << c.text;
    EXPECT_TRUE(test::at_line(s, kName, c.line)) << "expected line " << c.line << ": " << s.message();
  }
}

TEST(Hostile, BinaryStlThatStartsWithSolidAndHasTheWrongSizeSaysSo) {
  std::string f = encoded(test::icosphere(1), io::Format::Stl, io::Encoding::Binary);
  f.replace(0, 6, "solid ");
  f.resize(f.size() - 1);
  Status s;
  EXPECT_TRUE(fails_located(f, io::Format::Stl, &s));
  EXPECT_NE(s.message().find("binary STL that starts with 'solid'"), std::string::npos) << s.message();
}

TEST(Hostile, MalformedObjStatementsFailOnTheirLine) {
  const std::string cases[] = {"v 1 2\n",      "v 1 2 3 4 5\n", "v 1 2 3 4 5 6 7\n", "vn 1 2\n",       "vt\n",
                               "vt 1 2 3 4\n", "v 1 two 3\n",   "frobnicate 1\n",    "\x01\x02\x03\n", "v 1 2 3\x80\n"};
  for (const std::string& c : cases) {
    Status s;
    EXPECT_TRUE(fails_located("# header\n" + c, io::Format::Obj, &s)) << c;
    EXPECT_TRUE(test::at_line(s, kName, 2)) << c << ": " << s.message();
  }
  Status s;
  EXPECT_TRUE(fails_located(std::string("\xfe\xff\0v\0 \0"
                                        "1",
                                        8),
                            io::Format::Obj, &s));
  EXPECT_NE(s.message().find("UTF-16"), std::string::npos) << s.message();
}

TEST(Hostile, MalformedAsciiPlyBodiesFailOnTheirLine) {
  const std::string faces = "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  struct Case {
    std::string text;
    std::size_t line;
  };
  const Case cases[] = {
      {kPlyHead3 + faces + "0 0 0\n1 0 0\n0 1\n3 0 1 2\n", 12},          // missing value
      {kPlyHead3 + faces + "0 0 0\n1 0 0 7\n0 1 0\n3 0 1 2\n", 11},      // extra value
      {kPlyHead3 + faces + "0 0 0\n1 0 0\n0 1 0\n3 0 1\n", 13},          // short list
      {kPlyHead3 + faces + "0 0 0\n1 0 0\n0 1 0\n256 0 1 2\n", 13},      // count beyond uchar
      {kPlyHead3 + faces + "0 0 0\n1 0 0\n0 1 0\n-3 0 1 2\n", 13},       // negative count
      {kPlyHead3 + faces + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2 9\n", 13},      // extra item
      {kPlyHead3 + faces + "0 0 0\n1 0 0\n0 x 0\n3 0 1 2\n", 12},        // bad number
      {kPlyHead3 + faces + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2.5\n", 13},      // fractional index
      {kPlyHead3 + faces + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n" + "\n", 0},  // fine: trailing blank line
  };
  for (const Case& c : cases) {
    Status s;
    if (c.line == 0) {
      EXPECT_TRUE(test::read_bytes(c.text, io::Format::Ply)) << c.text;
      continue;
    }
    EXPECT_TRUE(fails_located(c.text, io::Format::Ply, &s)) << c.text;
    EXPECT_TRUE(test::at_line(s, kName, c.line)) << "expected line " << c.line << ": " << s.message();
  }
  // The file ending before the records do.
  Status s;
  EXPECT_TRUE(fails_located(kPlyHead3 + faces + "0 0 0\n1 0 0\n0 1 0\n", io::Format::Ply, &s));
}

// ---- fuzzing by mutation -------------------------------------------------

TEST(Hostile, MutatedFilesReadWellFormedOrFailLocatedWithBoundedMemory) {
  const Mesh m = test::with_all_attribute_kinds(test::icosphere(1));
  struct Seed {
    io::Format f;
    std::string bytes;
  };
  std::vector<Seed> seeds = {
      {io::Format::Ply, encoded(m, io::Format::Ply, io::Encoding::Binary)},
      {io::Format::Ply, encoded(m, io::Format::Ply, io::Encoding::BinaryBigEndian)},
      {io::Format::Ply, encoded(m, io::Format::Ply, io::Encoding::Ascii)},
      {io::Format::Ply, tetra_binary_ply(true, true, true)},
      {io::Format::Stl, encoded(m, io::Format::Stl, io::Encoding::Binary)},
      {io::Format::Stl, encoded(m, io::Format::Stl, io::Encoding::Ascii)},
      {io::Format::Obj, encoded(m, io::Format::Obj, io::Encoding::Ascii)},
  };
  std::mt19937 rng(20240601);
  std::size_t ok = 0, failed = 0;
  for (const Seed& seed : seeds) {
    for (int i = 0; i < 1500; ++i) {
      std::string b = seed.bytes;
      const int edits = 1 + static_cast<int>(rng() % 4);
      for (int e = 0; e < edits && !b.empty(); ++e) {
        const std::size_t at = rng() % b.size();
        switch (rng() % 6) {
          case 0: b[at] = static_cast<char>(rng()); break;        // random byte
          case 1: b[at] = "0123456789 \n-.e"[rng() % 15]; break;  // plausible text
          case 2: b.erase(at, 1 + rng() % 16); break;             // delete a run
          case 3: b.insert(at, std::string(1 + rng() % 8, static_cast<char>(rng()))); break;
          case 4: b.resize(at); break;              // truncate
          case 5: b.insert(at, "99999999"); break;  // inflate a number
        }
      }
      test::AllocationWatch watch;
      auto r = test::read_bytes(b, seed.f, nullptr, kName);
      if (r) {
        ++ok;
        ASSERT_TRUE(test::well_formed(*r)) << "seed " << int(seed.f) << " case " << i;
      } else {
        ++failed;
        ASSERT_TRUE(test::is_located_error(r.status(), kName)) << "seed " << int(seed.f) << " case " << i;
      }
      // Whatever the bytes say, memory stays proportional to their size.
      ASSERT_LE(watch.largest(), 16 * b.size() + (64u << 10)) << "seed " << int(seed.f) << " case " << i;
    }
  }
  // Both outcomes happen, or the mutations are not exercising anything.
  EXPECT_GT(ok, 100u);
  EXPECT_GT(failed, 1000u);
}
