// Draco forms (.drc, the chunked .pdrc stream, .glb): round trips of counts,
// topology, coordinates within the quantization step and attributes; chunk
// welding and seams; damaged streams; determinism; Debian's draco_decoder.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <unistd.h>

#include <oneapi/tbb/global_control.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <tuple>

#include "common/shapes.h"
#include "io_test_util.h"
#include "pare/io/draco_io.h"
#include "pare/io/mesh_io.h"
#include "pare/metrics/topology.h"

namespace pare::test {
namespace {

using io::DracoGrid;

std::span<const std::byte> bytes_of(const std::string& s) {
  return {reinterpret_cast<const std::byte*>(s.data()), s.size()};
}

// The grid key of a position: decoded positions sit on grid points, so the key
// of a decoded vertex equals the key of the vertex that was written.
std::tuple<long, long, long> key(const DracoGrid& g, const float* p) {
  const double s = g.step();
  return {std::lround((p[0] - g.origin[0]) / s), std::lround((p[1] - g.origin[1]) / s),
          std::lround((p[2] - g.origin[2]) / s)};
}

// For every decoded vertex the written vertex it came from (by grid key), and
// a check that each coordinate is within half a step (plus float rounding).
::testing::AssertionResult match_vertices(const Mesh& written, const Mesh& decoded, const DracoGrid& g,
                                          std::vector<std::size_t>& source) {
  std::map<std::tuple<long, long, long>, std::size_t> by_key;
  for (std::size_t v = 0; v < written.vertex_count(); ++v) by_key.emplace(key(g, &written.positions[3 * v]), v);
  const double tol = 0.5 * g.step() * 1.001 + 1e-6 * g.range;
  source.assign(decoded.vertex_count(), 0);
  for (std::size_t v = 0; v < decoded.vertex_count(); ++v) {
    // A written coordinate within rounding of a half step may land in the next cell.
    const auto [kx, ky, kz] = key(g, &decoded.positions[3 * v]);
    double best = INFINITY;
    std::size_t found = 0;
    for (long dx = -1; dx <= 1; ++dx)
      for (long dy = -1; dy <= 1; ++dy)
        for (long dz = -1; dz <= 1; ++dz) {
          const auto it = by_key.find({kx + dx, ky + dy, kz + dz});
          if (it == by_key.end()) continue;
          double d = 0;
          for (int c = 0; c < 3; ++c)
            d = std::max(d, std::abs(double(decoded.positions[3 * v + c]) - written.positions[3 * it->second + c]));
          if (d < best) {
            best = d;
            found = it->second;
          }
        }
    if (!(best <= tol))
      return ::testing::AssertionFailure()
             << "decoded vertex " << v << " is " << best << " from the nearest written one (> " << tol << ")";
    source[v] = found;
  }
  return ::testing::AssertionSuccess();
}

double value(const VertexAttribute& a, std::size_t v, std::uint32_t c) {
  const std::byte* p = a.data.data() + v * a.stride() + c * scalar_size(a.type);
  switch (a.type) {
    case ScalarType::Int8: return double(*reinterpret_cast<const std::int8_t*>(p));
    case ScalarType::UInt8: return double(*reinterpret_cast<const std::uint8_t*>(p));
    default: break;
  }
  double d = 0;
  switch (a.type) {
    case ScalarType::Int16: {
      std::int16_t x;
      std::memcpy(&x, p, 2);
      d = x;
      break;
    }
    case ScalarType::UInt16: {
      std::uint16_t x;
      std::memcpy(&x, p, 2);
      d = x;
      break;
    }
    case ScalarType::Int32: {
      std::int32_t x;
      std::memcpy(&x, p, 4);
      d = x;
      break;
    }
    case ScalarType::UInt32: {
      std::uint32_t x;
      std::memcpy(&x, p, 4);
      d = x;
      break;
    }
    case ScalarType::Float32: {
      float x;
      std::memcpy(&x, p, 4);
      d = x;
      break;
    }
    case ScalarType::Float64: {
      std::memcpy(&d, p, 8);
      break;
    }
    default: break;
  }
  return d;
}

// Attribute values of decoded vertex v against written vertex source[v]:
// integers and doubles exact, quantized floats within `float_tol` of their range.
void expect_attributes(const Mesh& written, const Mesh& decoded, const std::vector<std::size_t>& source) {
  ASSERT_EQ(decoded.attributes.size(), written.attributes.size());
  for (std::size_t i = 0; i < written.attributes.size(); ++i) {
    const VertexAttribute& w = written.attributes[i];
    const VertexAttribute& d = decoded.attributes[i];
    SCOPED_TRACE(w.name);
    EXPECT_EQ(d.name, w.name);
    EXPECT_EQ(d.semantic, w.semantic);
    ASSERT_EQ(d.type, w.type);
    ASSERT_EQ(d.components, w.components);
    double lo = INFINITY, hi = -INFINITY;
    for (std::size_t v = 0; v < written.vertex_count(); ++v)
      for (std::uint32_t c = 0; c < w.components; ++c) {
        lo = std::min(lo, value(w, v, c));
        hi = std::max(hi, value(w, v, c));
      }
    const bool quantized = w.type == ScalarType::Float32 && w.semantic != AttributeSemantic::Generic;
    // 10 bits over the range for colours and normals, 12 for texture coordinates; normals are octahedral.
    const double tol = quantized ? (hi - lo) / 1000.0 + 2e-3 : 0.0;
    for (std::size_t v = 0; v < decoded.vertex_count(); ++v)
      for (std::uint32_t c = 0; c < w.components; ++c)
        ASSERT_NEAR(value(d, v, c), value(w, source[v], c), tol) << "vertex " << v << " component " << c;
  }
}

Mesh sphere_with_attributes(int subdivisions) { return with_all_attribute_kinds(icosphere(subdivisions, 50.0f)); }

std::string encode_stream(const Mesh& m, std::size_t chunk_triangles, int bits = 14, int level = 7) {
  io::DracoStreamOptions o;
  o.bounds = compute_bounds(m.positions);
  o.quantization_bits = bits;
  o.compression_level = level;
  std::string out;
  io::DracoStreamWriter w;
  EXPECT_TRUE(w.open_memory(&out, o).is_ok());
  const Status s = io::write_draco_stream(m, w, chunk_triangles);
  EXPECT_TRUE(s.is_ok()) << s.message();
  const Status f = w.finish();
  EXPECT_TRUE(f.is_ok()) << f.message();
  return out;
}

// ---- .drc -------------------------------------------------------------------

TEST(DracoDrc, RoundTripKeepsTrianglesEulerAndCoordinatesWithinHalfAStep) {
  const Mesh m = icosphere(5, 80.0f);
  for (int bits : {11, 14, 16}) {
    SCOPED_TRACE(bits);
    io::WriteOptions o;
    o.quantization_bits = bits;
    auto bytes = io::encode_mesh(m, io::Format::Drc, o);
    ASSERT_TRUE(bytes) << bytes.status().message();
    auto back = read_bytes(bytes.value(), io::Format::Drc);
    ASSERT_TRUE(back) << back.status().message();
    EXPECT_TRUE(well_formed(back.value()));
    EXPECT_EQ(back->triangle_count(), m.triangle_count());
    EXPECT_EQ(metrics::analyze_topology(back.value()).euler, metrics::analyze_topology(m).euler);
    std::vector<std::size_t> source;
    EXPECT_TRUE(match_vertices(m, back.value(), io::make_draco_grid(compute_bounds(m.positions), bits), source));
  }
}

// A job gives its input's bounds (WriteOptions::grid_bounds), so the grid is
// the one its engine kept every new triangle's area on; the mesh inside is
// written on that grid, not on one over its own bounds.
TEST(DracoDrc, TheGridSpansTheBoundsGivenNotTheMeshs) {
  const Mesh m = icosphere(3, 10.0f);
  Bounds box = compute_bounds(m.positions);
  for (int k = 0; k < 3; ++k) box.min[k] -= 3.7f, box.max[k] += 1.3f;
  for (const io::Format f : {io::Format::Drc, io::Format::Glb, io::Format::DracoStream}) {
    SCOPED_TRACE(int(f));
    io::WriteOptions o;
    o.quantization_bits = 10;
    o.grid_bounds = box;
    auto bytes = io::encode_mesh(m, f, o);
    ASSERT_TRUE(bytes) << bytes.status().message();
    auto back = read_bytes(bytes.value(), f);
    ASSERT_TRUE(back) << back.status().message();
    const DracoGrid given = io::make_draco_grid(box, 10), own = io::make_draco_grid(compute_bounds(m.positions), 10);
    std::vector<std::size_t> source;
    EXPECT_TRUE(match_vertices(m, back.value(), given, source));
    // On the mesh's own grid the decoded vertices would sit elsewhere.
    std::size_t off_own = 0;
    for (std::size_t v = 0; v < back->vertex_count(); ++v) {
      const double q = (double(back->positions[3 * v]) - own.origin[0]) / own.step();
      off_own += std::abs(q - std::round(q)) > 0.01;
    }
    EXPECT_GT(off_own, back->vertex_count() / 2);
  }
}

TEST(DracoDrc, AttributesComeBackAsDracoAttributes) {
  const Mesh m = sphere_with_attributes(3);
  ScratchDir dir;
  io::WriteOptions o;
  o.quantization_bits = 16;
  ASSERT_TRUE(io::write_mesh(m, dir.file("a.drc"), o).is_ok());
  io::ReadInfo info;
  auto back = io::read_mesh(dir.file("a.drc"), &info);
  ASSERT_TRUE(back) << back.status().message();
  EXPECT_EQ(info.format, io::Format::Drc);
  std::vector<std::size_t> source;
  ASSERT_TRUE(match_vertices(m, back.value(), io::make_draco_grid(compute_bounds(m.positions), 16), source));
  expect_attributes(m, back.value(), source);
  // Component names ride in Draco attribute metadata.
  for (std::size_t i = 0; i < m.attributes.size(); ++i)
    EXPECT_EQ(back->attributes[i].component_names, m.attributes[i].component_names) << m.attributes[i].name;
}

TEST(DracoDrc, LevelZeroKeepsVertexOrder) {
  const Mesh m = torus(40, 20, 30.0f, 8.0f);
  io::WriteOptions o;
  o.compression_level = 0;
  o.quantization_bits = 16;
  auto bytes = io::encode_mesh(m, io::Format::Drc, o);
  ASSERT_TRUE(bytes);
  auto back = read_bytes(bytes.value(), io::Format::Drc);
  ASSERT_TRUE(back);
  ASSERT_EQ(back->vertex_count(), m.vertex_count());
  EXPECT_EQ(back->triangles, m.triangles);
  const double step = io::make_draco_grid(compute_bounds(m.positions), 16).step();
  for (std::size_t i = 0; i < m.positions.size(); ++i) ASSERT_NEAR(back->positions[i], m.positions[i], 0.51 * step);
}

TEST(DracoDrc, AutomaticBitsFollowTheStatedRule) {
  const Mesh m = icosphere(3, 100.0f);
  const Bounds b = compute_bounds(m.positions);
  const int bits = io::make_draco_grid(b, 0).bits;
  const auto error = [&](int q) { return 0.5 * std::sqrt(3.0) * b.longest_side() / double((1u << q) - 1); };
  EXPECT_LE(error(bits), io::kAutoQuantizationErrorFraction * b.diagonal());
  EXPECT_GT(error(bits - 1), io::kAutoQuantizationErrorFraction * b.diagonal());
  EXPECT_EQ(bits, 14);  // a cube-shaped box: sqrt(3)/2 * L / (2^q - 1) <= 5e-5 * sqrt(3) * L
}

TEST(DracoDrc, BadOptionsAreInvalidArgument) {
  const Mesh m = icosphere(1);
  io::WriteOptions o;
  o.quantization_bits = 4;
  EXPECT_EQ(io::encode_mesh(m, io::Format::Drc, o).status().code(), ErrorCode::InvalidArgument);
  o.quantization_bits = 0;
  o.compression_level = 11;
  EXPECT_EQ(io::encode_mesh(m, io::Format::Glb, o).status().code(), ErrorCode::InvalidArgument);
  EXPECT_EQ(io::encode_mesh(m, io::Format::DracoStream, o).status().code(), ErrorCode::InvalidArgument);
}

TEST(DracoDrc, DamagedBytesAreLocatedErrorsNeverCrashes) {
  const Mesh m = sphere_with_attributes(2);
  auto bytes = io::encode_mesh(m, io::Format::Drc);
  ASSERT_TRUE(bytes);
  const std::string& good = bytes.value();
  for (std::size_t cut :
       {std::size_t{0}, std::size_t{3}, std::size_t{10}, good.size() / 3, good.size() / 2, good.size() - 1}) {
    auto r = read_bytes(good.substr(0, cut), io::Format::Drc);
    if (!r) {
      EXPECT_TRUE(is_located_error(r.status(), "input")) << r.status().message();
    }
  }
  for (std::size_t at = 5; at < good.size(); at += good.size() / 40 + 1) {
    std::string bad = good;
    bad[at] = static_cast<char>(bad[at] ^ 0x5a);
    auto r = read_bytes(bad, io::Format::Drc);
    if (r) {
      EXPECT_TRUE(well_formed(r.value()));
    } else {
      EXPECT_NE(r.status().message().find("input"), std::string::npos);
    }
  }
}

TEST(DracoDrc, EmptyAndTinyMeshes) {
  Mesh empty;
  for (io::Format f : {io::Format::Drc, io::Format::DracoStream, io::Format::Glb}) {
    SCOPED_TRACE(std::string(io::format_name(f)));
    auto bytes = io::encode_mesh(empty, f);
    // Draco cannot decode a mesh without points; the stream just has no chunks.
    if (f != io::Format::DracoStream) {
      EXPECT_EQ(bytes.status().code(), ErrorCode::InvalidArgument);
    } else {
      ASSERT_TRUE(bytes) << bytes.status().message();
      auto back = read_bytes(bytes.value(), f);
      ASSERT_TRUE(back) << back.status().message();
      EXPECT_EQ(back->triangle_count(), 0u);
    }
    Mesh one;
    one.positions = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    one.triangles = {0, 1, 2};
    bytes = io::encode_mesh(one, f);
    ASSERT_TRUE(bytes) << bytes.status().message();
    auto back = read_bytes(bytes.value(), f);
    ASSERT_TRUE(back) << back.status().message();
    EXPECT_EQ(back->triangle_count(), 1u);
  }
}

// The header check refuses more than 1024 faces per byte; the densest real
// encoding, a regular grid at the highest compression, must stay well under it
// and decode. (A 1001 x 1001 grid measured 39 faces per byte.)
TEST(DracoDrc, TheDensestRegularGridIsNotRefusedByTheCountCheck) {
  const Mesh m = grid(300);
  for (int level : {7, 10}) {
    SCOPED_TRACE(level);
    io::WriteOptions o;
    o.quantization_bits = 11;
    o.compression_level = level;
    auto bytes = io::encode_mesh(m, io::Format::Drc, o);
    ASSERT_TRUE(bytes) << bytes.status().message();
    const double per_byte = double(m.triangle_count()) / double(bytes->size());
    EXPECT_GT(per_byte, 10.0) << "the grid is no longer the dense case this test is about";
    EXPECT_LT(per_byte, 1024.0 / 4);
    auto back = read_bytes(bytes.value(), io::Format::Drc);
    ASSERT_TRUE(back) << back.status().message();
    EXPECT_EQ(back->triangle_count(), m.triangle_count());
  }
}

// Debian's draco_decoder is a decoder pare does not contain: it must read
// pare's .drc back to the same triangles and coordinates.
TEST(DracoDrc, DebianDracoDecoderReadsIt) {
  const char* tool = "/usr/bin/draco_decoder";
  if (::access(tool, X_OK) != 0) GTEST_SKIP() << "draco_decoder not installed (Debian package 'draco')";
  const Mesh m = torus(60, 24, 40.0f, 10.0f);
  ScratchDir dir;
  io::WriteOptions o;
  o.quantization_bits = 14;
  ASSERT_TRUE(io::write_mesh(m, dir.file("t.drc"), o).is_ok());
  const std::string cmd = std::string(tool) + " -i " + dir.file("t.drc") + " -o " + dir.file("t.ply") + " > " +
                          dir.file("log.txt") + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << read_file_bytes(dir.file("log.txt"));
  auto back = io::read_mesh(dir.file("t.ply"));
  ASSERT_TRUE(back) << back.status().message();
  EXPECT_EQ(back->triangle_count(), m.triangle_count());
  EXPECT_EQ(back->vertex_count(), m.vertex_count());
  EXPECT_EQ(metrics::analyze_topology(back.value()).euler, 0);
  std::vector<std::size_t> source;
  EXPECT_TRUE(match_vertices(m, back.value(), io::make_draco_grid(compute_bounds(m.positions), 14), source));
}

// ---- the chunked stream --------------------------------------------------------

TEST(DracoStream, WeldsChunksIntoTheClosedMeshInOriginalOrder) {
  const Mesh m = sphere_with_attributes(5);  // 20480 triangles
  const std::string bytes = encode_stream(m, 2000, 16);
  auto table = io::read_draco_stream_table(bytes_of(bytes), "s.pdrc");
  ASSERT_TRUE(table) << table.status().message();
  EXPECT_TRUE(table->complete) << table->error.message();
  EXPECT_GE(table->chunks.size(), 8u);
  auto back = read_bytes(bytes, io::Format::DracoStream);
  ASSERT_TRUE(back) << back.status().message();
  ASSERT_EQ(back->vertex_count(), m.vertex_count());
  EXPECT_EQ(back->triangle_count(), m.triangle_count());
  const metrics::TopologyStats t = metrics::analyze_topology(back.value());
  EXPECT_TRUE(t.is_closed());
  EXPECT_TRUE(t.is_manifold());
  EXPECT_EQ(t.euler, 2);
  EXPECT_EQ(t.components, 1u);
  // Global ids 0..n-1 give the vertices back in their order.
  std::vector<std::size_t> source(m.vertex_count());
  const double step = io::make_draco_grid(compute_bounds(m.positions), 16).step();
  for (std::size_t v = 0; v < m.vertex_count(); ++v) {
    source[v] = v;
    for (int c = 0; c < 3; ++c) ASSERT_NEAR(back->positions[3 * v + c], m.positions[3 * v + c], 0.51 * step);
  }
  expect_attributes(m, back.value(), source);
}

TEST(DracoStream, SeamVerticesDecodeToIdenticalCoordinatesInEveryChunk) {
  const Mesh m = icosphere(5, 123.4f);
  const std::string bytes = encode_stream(m, 3000, 11);
  auto reader = io::DracoStreamReader::open(bytes_of(bytes), "s.pdrc");
  ASSERT_TRUE(reader) << reader.status().message();
  std::map<VertexIndex, std::array<float, 3>> seen;
  std::size_t shared = 0, chunks = 0, decoded_points = 0;
  std::map<std::array<float, 3>, int> by_position;
  io::DracoChunk c;
  for (;;) {
    auto more = reader->next(c);
    ASSERT_TRUE(more) << more.status().message();
    if (!more.value()) break;
    ++chunks;
    decoded_points += c.mesh.vertex_count();
    for (std::size_t p = 0; p < c.global_ids.size(); ++p) {
      const std::array<float, 3> xyz = {c.mesh.positions[3 * p], c.mesh.positions[3 * p + 1],
                                        c.mesh.positions[3 * p + 2]};
      by_position[xyz] = 1;
      auto [it, fresh] = seen.emplace(c.global_ids[p], xyz);
      if (!fresh) {
        ++shared;
        ASSERT_EQ(it->second, xyz) << "vertex id " << c.global_ids[p] << " differs between chunks";
      }
    }
  }
  EXPECT_GT(chunks, 4u);
  EXPECT_GT(shared, 100u);
  EXPECT_EQ(seen.size(), m.vertex_count());
  // Welding by position alone gives the same vertices: the seams share one grid.
  EXPECT_EQ(by_position.size(), m.vertex_count());
  EXPECT_GT(decoded_points, m.vertex_count());
}

TEST(DracoStream, TruncationNamesTheChunkAndOffsetAndEarlierChunksStayReadable) {
  const Mesh m = icosphere(5, 10.0f);
  const std::string bytes = encode_stream(m, 3000);
  auto table = io::read_draco_stream_table(bytes_of(bytes), "s.pdrc");
  ASSERT_TRUE(table);
  ASSERT_GE(table->chunks.size(), 4u);
  const io::DracoChunkEntry& third = table->chunks[2];
  const std::string cut = bytes.substr(0, third.offset + 56 + third.draco_bytes / 2);
  auto r = read_bytes(cut, io::Format::DracoStream, nullptr, "s.pdrc");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.status().code(), ErrorCode::InvalidInput);
  const std::string want = "s.pdrc: chunk 2 at byte " + std::to_string(third.offset) + ": ";
  EXPECT_EQ(r.status().message().rfind(want, 0), 0u) << r.status().message();
  EXPECT_NE(r.status().message().find("truncated"), std::string::npos);

  auto reader = io::DracoStreamReader::open(bytes_of(cut), "s.pdrc");
  ASSERT_TRUE(reader);
  io::DracoChunk c;
  for (int i = 0; i < 2; ++i) {
    auto more = reader->next(c);
    ASSERT_TRUE(more) << more.status().message();
    ASSERT_TRUE(more.value());
    EXPECT_EQ(c.entry.index, std::uint32_t(i));
    EXPECT_EQ(c.mesh.triangle_count(), table->chunks[i].triangles);
  }
  auto more = reader->next(c);
  ASSERT_FALSE(more);
  EXPECT_EQ(more.status().message().rfind(want, 0), 0u);

  // Cut inside a record header, and just before the trailer.
  r = read_bytes(bytes.substr(0, third.offset + 20), io::Format::DracoStream, nullptr, "s.pdrc");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.status().message().rfind(want, 0), 0u) << r.status().message();
  const io::DracoChunkEntry& last = table->chunks.back();
  const std::uint64_t end = last.offset + 56 + last.draco_bytes;
  r = read_bytes(bytes.substr(0, end), io::Format::DracoStream, nullptr, "s.pdrc");
  ASSERT_FALSE(r);
  EXPECT_NE(r.status().message().find("at byte " + std::to_string(end) + ": "), std::string::npos)
      << r.status().message();
  r = read_bytes(bytes.substr(0, 50), io::Format::DracoStream, nullptr, "s.pdrc");
  ASSERT_FALSE(r);
  EXPECT_TRUE(is_located_error(r.status(), "s.pdrc")) << r.status().message();
}

TEST(DracoStream, CorruptionNamesTheChunkAndOffset) {
  const Mesh m = icosphere(4, 10.0f);
  const std::string bytes = encode_stream(m, 1000);
  auto table = io::read_draco_stream_table(bytes_of(bytes), "s.pdrc");
  ASSERT_TRUE(table);
  ASSERT_GE(table->chunks.size(), 3u);
  const io::DracoChunkEntry& second = table->chunks[1];
  for (std::uint64_t at : {second.offset + 9, second.offset + 56 + second.draco_bytes / 2}) {
    std::string bad = bytes;
    bad[at] = static_cast<char>(bad[at] ^ 0x01);
    auto r = read_bytes(bad, io::Format::DracoStream, nullptr, "s.pdrc");
    ASSERT_FALSE(r);
    EXPECT_EQ(r.status().message().rfind("s.pdrc: chunk 1 at byte " + std::to_string(second.offset) + ": ", 0), 0u)
        << r.status().message();
    EXPECT_NE(r.status().message().find("corrupted"), std::string::npos);
    auto t = io::read_draco_stream_table(bytes_of(bad), "s.pdrc");
    ASSERT_TRUE(t);
    EXPECT_FALSE(t->complete);
    EXPECT_EQ(t->chunks.size(), 1u);
  }
  std::string bad = bytes;
  bad[30] = static_cast<char>(bad[30] ^ 0x10);
  auto r = read_bytes(bad, io::Format::DracoStream, nullptr, "s.pdrc");
  ASSERT_FALSE(r);
  EXPECT_TRUE(is_located_error(r.status(), "s.pdrc")) << r.status().message();
}

TEST(DracoStream, SameBytesTwiceAndForOneOrTwoThreads) {
  const Mesh m = sphere_with_attributes(5);
  std::string one, two;
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    one = encode_stream(m, 1500);
  }
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
    two = encode_stream(m, 1500);
  }
  EXPECT_EQ(one, two);
  EXPECT_EQ(encode_stream(m, 1500), one);
  auto a = io::encode_mesh(m, io::Format::DracoStream);
  auto b = io::encode_mesh(m, io::Format::DracoStream);
  ASSERT_TRUE(a && b);
  EXPECT_EQ(a.value(), b.value());
}

TEST(DracoStream, StreamingWriterOnADescriptorAndHandMadeChunks) {
  // Two chunks of a grid sharing the middle column, written one by one as a
  // pipeline would, with ids of the whole mesh.
  const Mesh g = grid(8, 10.0f);  // 9 x 9 vertices
  ScratchDir dir;
  const std::string path = dir.file("fd.pdrc");
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  ASSERT_GE(fd, 0);
  io::DracoStreamOptions o;
  o.bounds = compute_bounds(g.positions);
  o.quantization_bits = 12;
  io::DracoStreamWriter w;
  ASSERT_TRUE(w.open_fd(fd, o, path).is_ok());
  for (int half = 0; half < 2; ++half) {
    Mesh chunk;
    std::vector<VertexIndex> ids, local(g.vertex_count(), kInvalidVertex);
    for (std::size_t t = 0; t < g.triangle_count(); ++t) {
      float cx = 0;
      for (int c = 0; c < 3; ++c) cx += g.positions[3 * g.triangles[3 * t + c]];
      if ((cx / 3 < 5.0f) != (half == 0)) continue;
      for (int c = 0; c < 3; ++c) {
        const VertexIndex v = g.triangles[3 * t + c];
        if (local[v] == kInvalidVertex) {
          local[v] = static_cast<VertexIndex>(ids.size());
          ids.push_back(v);
          chunk.positions.insert(chunk.positions.end(), &g.positions[3 * v], &g.positions[3 * v] + 3);
        }
        chunk.triangles.push_back(local[v]);
      }
    }
    ASSERT_TRUE(w.write_chunk(chunk, ids).is_ok());
  }
  Mesh outside;
  outside.positions = {100, 100, 100};
  const std::vector<VertexIndex> id0 = {0};
  EXPECT_EQ(w.write_chunk(outside, id0).code(), ErrorCode::InvalidArgument);
  ::close(fd);
  // The failed chunk stops the writer; start again for the real check.
  const int fd2 = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  io::DracoStreamWriter w2;
  ASSERT_TRUE(w2.open_fd(fd2, o, path).is_ok());
  std::vector<VertexIndex> all(g.vertex_count());
  for (std::size_t v = 0; v < all.size(); ++v) all[v] = static_cast<VertexIndex>(v);
  ASSERT_TRUE(io::write_draco_stream(g, w2, 40).is_ok());
  ASSERT_TRUE(w2.finish().is_ok());
  ::close(fd2);
  io::ReadInfo info;
  auto back = io::read_mesh(path, &info);
  ASSERT_TRUE(back) << back.status().message();
  EXPECT_EQ(info.format, io::Format::DracoStream);
  EXPECT_EQ(back->vertex_count(), g.vertex_count());
  EXPECT_EQ(back->triangle_count(), g.triangle_count());
  const metrics::TopologyStats t = metrics::analyze_topology(back.value());
  EXPECT_EQ(t.boundary_loops, 1u);
  EXPECT_EQ(t.euler, 1);
  auto table = io::read_draco_stream_table(path);
  ASSERT_TRUE(table);
  EXPECT_TRUE(table->complete);
  EXPECT_EQ(table->header.chunk_count, 4u);  // streamed: only the trailer knew
}

TEST(DracoStream, UnfinishedPathWriterLeavesNoFile) {
  ScratchDir dir;
  const Mesh m = icosphere(2);
  {
    io::DracoStreamOptions o;
    o.bounds = compute_bounds(m.positions);
    io::DracoStreamWriter w;
    ASSERT_TRUE(w.open(dir.file("x.pdrc"), o).is_ok());
    std::vector<VertexIndex> ids(m.vertex_count());
    for (std::size_t v = 0; v < ids.size(); ++v) ids[v] = static_cast<VertexIndex>(v);
    ASSERT_TRUE(w.write_chunk(m, ids).is_ok());
    EXPECT_EQ(dir.entries().size(), 1u);  // the temporary
  }
  EXPECT_TRUE(dir.entries().empty());
  ASSERT_TRUE(io::write_mesh(m, dir.file("y.pdrc")).is_ok());
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"y.pdrc"});
}

TEST(DracoStream, ALargerSurfaceInSeveralDefaultChunksIsWatertight) {
  Mesh m = icosphere(7, 90.0f);  // 327680 triangles: four chunks of the default size
  jitter_radial(m, 0.5f, 7);
  ScratchDir dir;
  ASSERT_TRUE(io::write_mesh(m, dir.file("big.pdrc")).is_ok());
  auto table = io::read_draco_stream_table(dir.file("big.pdrc"));
  ASSERT_TRUE(table);
  EXPECT_EQ(table->chunks.size(), 4u);
  EXPECT_EQ(table->header.triangle_count, m.triangle_count());
  auto back = io::read_mesh(dir.file("big.pdrc"));
  ASSERT_TRUE(back) << back.status().message();
  const metrics::TopologyStats t = metrics::analyze_topology(back.value());
  EXPECT_TRUE(t.is_closed());
  EXPECT_TRUE(t.is_manifold());
  EXPECT_EQ(t.euler, 2);
}

// ---- .glb -------------------------------------------------------------------

TEST(DracoGlb, RoundTripWithColourTexCoordAndNormal) {
  Mesh m = icosphere(4, 30.0f);
  const std::size_t n = m.vertex_count();
  std::vector<std::uint8_t> rgb;
  std::vector<float> uv, nrm;
  for (std::size_t v = 0; v < n; ++v) {
    const float* p = &m.positions[3 * v];
    for (int c = 0; c < 3; ++c) rgb.push_back(static_cast<std::uint8_t>(128 + p[c] * 4));
    uv.push_back(0.5f + p[0] / 60.0f);
    uv.push_back(0.5f + p[1] / 60.0f);
    for (int c = 0; c < 3; ++c) nrm.push_back(p[c] / 30.0f);
  }
  m.attributes.push_back(make_attribute("color", AttributeSemantic::Color, ScalarType::UInt8, 3, rgb));
  m.attributes.push_back(make_attribute("texcoord", AttributeSemantic::TexCoord, ScalarType::Float32, 2, uv));
  m.attributes.push_back(make_attribute("normal", AttributeSemantic::Normal, ScalarType::Float32, 3, nrm));
  ScratchDir dir;
  io::WriteOptions o;
  o.quantization_bits = 14;
  ASSERT_TRUE(io::write_mesh(m, dir.file("m.glb"), o).is_ok());
  const std::string file = read_file_bytes(dir.file("m.glb"));
  EXPECT_EQ(file.substr(0, 4), "glTF");
  EXPECT_EQ(file.size() % 4, 0u);
  for (const char* s : {"KHR_draco_mesh_compression", "extensionsRequired", "COLOR_0", "TEXCOORD_0", "NORMAL"})
    EXPECT_NE(file.find(s), std::string::npos) << s;
  io::ReadInfo info;
  auto back = io::read_mesh(dir.file("m.glb"), &info);
  ASSERT_TRUE(back) << back.status().message();
  EXPECT_EQ(info.format, io::Format::Glb);
  EXPECT_EQ(back->triangle_count(), m.triangle_count());
  EXPECT_EQ(metrics::analyze_topology(back.value()).euler, 2);
  std::vector<std::size_t> source;
  ASSERT_TRUE(match_vertices(m, back.value(), io::make_draco_grid(compute_bounds(m.positions), 14), source));
  expect_attributes(m, back.value(), source);
}

TEST(DracoGlb, DamagedFilesAreErrors) {
  const Mesh m = icosphere(2);
  auto bytes = io::encode_mesh(m, io::Format::Glb);
  ASSERT_TRUE(bytes);
  const std::string& good = bytes.value();
  for (std::size_t cut : {std::size_t{4}, std::size_t{19}, std::size_t{40}, good.size() - 9}) {
    auto r = read_bytes(good.substr(0, cut), io::Format::Glb, nullptr, "m.glb");
    ASSERT_FALSE(r) << cut;
    EXPECT_NE(r.status().message().find("m.glb"), std::string::npos);
  }
  std::string bad = good;
  bad[20] = '#';  // the JSON's opening brace
  EXPECT_FALSE(read_bytes(bad, io::Format::Glb));
}

}  // namespace
}  // namespace pare::test

namespace pare::test {
namespace {

// Plain (uncompressed) .glb files from other writers: Debian's assimp-testmodels.
TEST(DracoGlb, OtherWritersPlainGlbReadOrFailCleanly) {
  const std::filesystem::path dir = "/usr/share/assimp/models/glTF2";
  if (!std::filesystem::is_directory(dir)) GTEST_SKIP() << dir << " is missing (apt-get install assimp-testmodels)";
  std::size_t read_ok = 0;
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir)) {
    if (e.path().extension() != ".glb") continue;
    auto r = io::read_mesh(e.path().string());
    if (r) {
      ++read_ok;
      EXPECT_TRUE(well_formed(r.value())) << e.path();
      EXPECT_GT(r->triangle_count(), 0u) << e.path();
    } else {
      EXPECT_EQ(r.status().message().rfind(e.path().string() + ": ", 0), 0u) << r.status().message();
    }
  }
  EXPECT_GE(read_ok, 2u);
}

}  // namespace
}  // namespace pare::test
