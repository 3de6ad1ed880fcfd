// Draco output sizes and speeds against binary PLY, for one mesh file:
//   pare_draco_bench MESH [--runs N] [--level L]
// prints one line per case (bytes, bits per triangle, median encode and decode
// seconds over N runs, in memory so the disk is not measured), then decodes the
// chunked stream chunk by chunk, welds it by global id and by position, and
// reports whether the result is watertight with the input's Euler characteristic.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <span>
#include <string>
#include <vector>

#include "pare/io/draco_io.h"
#include "pare/io/mesh_io.h"
#include "pare/metrics/topology.h"

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

std::span<const std::byte> bytes_of(const std::string& s) {
  return {reinterpret_cast<const std::byte*>(s.data()), s.size()};
}

struct Case {
  const char* name;
  pare::io::Format format;
  int bits;
};

int fail(const pare::Status& s) {
  std::fprintf(stderr, "error: %s\n", s.message().c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s MESH [--runs N] [--level L]\n", argv[0]);
    return 2;
  }
  const std::string path = argv[1];
  int runs = 5, level = pare::io::kDefaultCompressionLevel;
  for (int i = 2; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--runs") == 0) runs = std::max(1, std::atoi(argv[i + 1]));
    if (std::strcmp(argv[i], "--level") == 0) level = std::atoi(argv[i + 1]);
  }
  auto read = pare::io::read_mesh(path);
  if (!read) return fail(read.status());
  const pare::Mesh& mesh = read.value();
  const double tris = double(mesh.triangle_count());
  const pare::Bounds bounds = pare::compute_bounds(mesh.positions);
  const pare::metrics::TopologyStats before = pare::metrics::analyze_topology(mesh);
  std::map<std::array<float, 3>, int> distinct;
  for (std::size_t v = 0; v < mesh.vertex_count(); ++v)
    distinct[{mesh.positions[3 * v], mesh.positions[3 * v + 1], mesh.positions[3 * v + 2]}] = 1;
  std::printf("input: %zu vertices at %zu distinct positions\n", mesh.vertex_count(), distinct.size());
  std::printf("input %s: %zu vertices, %zu triangles, Euler %lld, diagonal %.4g, auto bits %d\n", path.c_str(),
              mesh.vertex_count(), mesh.triangle_count(), (long long)before.euler, bounds.diagonal(),
              pare::io::make_draco_grid(bounds, 0).bits);

  const Case cases[] = {
      {"ply-binary", pare::io::Format::Ply, 0},        {"drc-q11", pare::io::Format::Drc, 11},
      {"drc-q14", pare::io::Format::Drc, 14},          {"drc-q16", pare::io::Format::Drc, 16},
      {"pdrc-q11", pare::io::Format::DracoStream, 11}, {"pdrc-q14", pare::io::Format::DracoStream, 14},
      {"pdrc-q16", pare::io::Format::DracoStream, 16}, {"glb-q14", pare::io::Format::Glb, 14},
  };
  std::printf("%-11s %12s %9s %10s %10s %12s\n", "case", "bytes", "bits/tri", "encode_s", "decode_s", "max_err");
  for (const Case& c : cases) {
    pare::io::WriteOptions o;
    o.quantization_bits = c.bits;
    o.compression_level = level;
    std::vector<double> enc, dec;
    std::string bytes;
    for (int r = 0; r < runs; ++r) {
      const auto t0 = Clock::now();
      auto e = pare::io::encode_mesh(mesh, c.format, o);
      enc.push_back(seconds_since(t0));
      if (!e) return fail(e.status());
      bytes = std::move(e.value());
    }
    pare::Mesh back;
    for (int r = 0; r < runs; ++r) {
      const auto t0 = Clock::now();
      auto d = pare::io::read_mesh_from_memory(bytes_of(bytes), c.format, c.name);
      dec.push_back(seconds_since(t0));
      if (!d) return fail(d.status());
      back = std::move(d.value());
    }
    // Same order only for PLY and the stream (welded by id): there the error is measurable per vertex.
    double max_err = -1;
    if ((c.format == pare::io::Format::Ply || c.format == pare::io::Format::DracoStream) &&
        back.positions.size() == mesh.positions.size()) {
      max_err = 0;
      for (std::size_t i = 0; i < mesh.positions.size(); ++i)
        max_err = std::max(max_err, double(std::abs(back.positions[i] - mesh.positions[i])));
    }
    std::printf("%-11s %12zu %9.2f %10.4f %10.4f %12.4g\n", c.name, bytes.size(), 8.0 * double(bytes.size()) / tris,
                median(enc), median(dec), max_err);
  }

  // The chunked stream decoded chunk by chunk, welded two ways, at the automatic
  // bits and finer: by position, distinct vertices closer than a step merge.
  for (int bits : {0, 16, 20}) {
    pare::io::WriteOptions o;
    o.quantization_bits = bits;
    auto stream = pare::io::encode_mesh(mesh, pare::io::Format::DracoStream, o);
    if (!stream) return fail(stream.status());
    auto reader = pare::io::DracoStreamReader::open(bytes_of(stream.value()), "stream");
    if (!reader) return fail(reader.status());
    std::vector<pare::io::DracoChunk> chunks;
    for (;;) {
      pare::io::DracoChunk c;
      auto more = reader->next(c);
      if (!more) return fail(more.status());
      if (!more.value()) break;
      chunks.push_back(std::move(c));
    }
    auto welded = pare::io::weld_draco_chunks(chunks, "stream");
    if (!welded) return fail(welded.status());
    const pare::metrics::TopologyStats by_id = pare::metrics::analyze_topology(welded.value());
    // By position: the shared grid makes a seam vertex decode identically in every chunk.
    pare::Mesh by_pos;
    std::map<std::array<float, 3>, pare::VertexIndex> index;
    for (const pare::io::DracoChunk& c : chunks) {
      std::vector<pare::VertexIndex> local(c.mesh.vertex_count());
      for (std::size_t p = 0; p < local.size(); ++p) {
        const std::array<float, 3> k = {c.mesh.positions[3 * p], c.mesh.positions[3 * p + 1],
                                        c.mesh.positions[3 * p + 2]};
        auto [it, fresh] = index.emplace(k, pare::VertexIndex(by_pos.vertex_count()));
        if (fresh) by_pos.positions.insert(by_pos.positions.end(), k.begin(), k.end());
        local[p] = it->second;
      }
      for (pare::VertexIndex v : c.mesh.triangles) by_pos.triangles.push_back(local[v]);
    }
    const pare::metrics::TopologyStats by_position = pare::metrics::analyze_topology(by_pos);
    std::printf("stream: %zu chunks, %zu bytes (auto bits %d)\n", chunks.size(), stream->size(),
                reader->header().grid.bits);
    const auto report = [&](const char* how, const pare::metrics::TopologyStats& t) {
      std::printf(
          "welded by %-8s: %llu vertices, %llu triangles, boundary edges %llu, non-manifold edges %llu, "
          "Euler %lld (input %lld) -> %s\n",
          how, (unsigned long long)t.vertices, (unsigned long long)t.triangles, (unsigned long long)t.boundary_edges,
          (unsigned long long)t.non_manifold_edges, (long long)t.euler, (long long)before.euler,
          t.boundary_edges == before.boundary_edges && t.euler == before.euler ? "same" : "DIFFERENT");
    };
    report("id", by_id);
    report("position", by_position);
  }
  return 0;
}
