// Fuzz target: pare's chunked Draco stream (.pdrc, docs/draco.md) three ways:
// read whole and welded (read_mesh_from_memory), chunk by chunk
// (DracoStreamReader, as the pipeline and `pare info` do), and as a table
// without decoding (read_draco_stream_table).
#include <cstddef>
#include <cstdint>

#include "fuzz_common.h"
#include "pare/io/draco_io.h"
#include "pare/io/mesh_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace pare;
  const auto bytes = fuzz::bytes_of(data, size);

  Result<Mesh> whole = io::read_mesh_from_memory(bytes, io::Format::DracoStream, fuzz::kName);
  if (whole)
    fuzz::check_mesh(whole.value());
  else
    fuzz::check_error(whole.status());

  Result<io::DracoStreamReader> reader = io::DracoStreamReader::open(bytes, std::string(fuzz::kName));
  if (!reader) {
    fuzz::check_error(reader.status());
  } else {
    io::DracoChunk chunk;
    for (int guard = 0; guard < 100000; ++guard) {
      Result<bool> more = reader.value().next(chunk);
      if (!more) {
        fuzz::check_error(more.status());
        break;
      }
      if (!more.value()) break;
      fuzz::check_mesh(chunk.mesh);
      if (chunk.global_ids.size() != chunk.mesh.vertex_count()) fuzz::broken("a chunk's ids do not match its vertices");
      if (reader.value().offset() > size) fuzz::broken("the reader's offset is past the end");
    }
  }

  Result<io::DracoStreamTable> table = io::read_draco_stream_table(bytes, fuzz::kName);
  if (!table) {
    fuzz::check_error(table.status());
  } else {
    for (const io::DracoChunkEntry& e : table.value().chunks)
      if (e.offset > size || e.draco_bytes > size) fuzz::broken("a table entry points past the end");
    if (!table.value().complete) fuzz::check_error(table.value().error);
  }
  return 0;
}
