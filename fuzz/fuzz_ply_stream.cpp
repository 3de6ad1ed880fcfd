// Fuzz target: the streaming PLY parser (io/src's read_ply with a PlyStream),
// the path `pare decimate` reads every PLY through. Vertices are handed over
// once, triangles in small blocks, and the parser reports how far it has read
// so the caller can release pages. Checked against the in-core parser on the
// same bytes: the same verdict, and the same triangles in the same order.
//
// note: the hand-over moves the positions and attributes out, not the whole
// Mesh: a faces-before-vertices file still carries its held faces in
// Mesh::triangles at that point (see tests/io/hostile_files_test.cpp,
// PlyStreamFacesBeforeVerticesLoseTheirTriangles).
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "fuzz_common.h"
#include "io_common.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace pare;
  const auto bytes = fuzz::bytes_of(data, size);
  Mesh vertices;
  bool got_vertices = false;
  std::vector<VertexIndex> streamed;
  std::size_t released = 0;
  io::detail::PlyStream stream;
  stream.block_triangles = 3;  // small, so block boundaries are exercised
  stream.vertices = [&](Mesh& v) {
    if (got_vertices) fuzz::broken("vertices were handed over twice");
    got_vertices = true;
    vertices.positions = std::move(v.positions);
    vertices.attributes = std::move(v.attributes);
    fuzz::check_mesh(vertices);
    return Status::ok();
  };
  stream.triangles = [&](std::span<const VertexIndex> t) {
    if (!got_vertices) fuzz::broken("triangles came before the vertices");
    if (t.size() % 3 != 0) fuzz::broken("a triangle block is not index triples");
    for (VertexIndex i : t)
      if (std::size_t(i) >= vertices.vertex_count()) fuzz::broken("a streamed triangle index is out of range");
    streamed.insert(streamed.end(), t.begin(), t.end());
    return Status::ok();
  };
  // note: offset 0 releases nothing (the ASCII parser passes it).
  stream.release = [&](std::size_t offset) {
    if (offset > size || (offset != 0 && offset < released))
      fuzz::broken("the released offset went back or past the end");
    released = std::max(released, offset);
  };
  io::ReadInfo info, in_core_info;
  Result<Mesh> m = io::detail::read_ply(bytes, fuzz::kName, info, &stream);
  Result<Mesh> in_core = io::detail::read_ply(bytes, fuzz::kName, in_core_info);
  if (m.is_ok() != in_core.is_ok()) fuzz::broken("streaming and in-core reads disagree on the verdict");
  if (!m) {
    fuzz::check_error(m.status());
    return 0;
  }
  if (!got_vertices) fuzz::broken("a successful stream never handed over its vertices");
  if (streamed != in_core.value().triangles) fuzz::broken("the streamed triangles differ from the in-core read");
  if (vertices.positions != in_core.value().positions)
    fuzz::broken("the streamed vertices differ from the in-core read");
  return 0;
}
