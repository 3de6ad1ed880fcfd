// Fuzz target: read_mesh_from_memory as Format::Ply.
// PLY, ASCII and binary (little and big endian): the header decides which parser runs.
#include <cstddef>
#include <cstdint>

#include "fuzz_common.h"
#include "pare/io/mesh_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace pare;
  io::ReadInfo info;
  Result<Mesh> m = io::read_mesh_from_memory(fuzz::bytes_of(data, size), io::Format::Ply, fuzz::kName, &info);
  if (m)
    fuzz::check_mesh(m.value());
  else
    fuzz::check_error(m.status());
  return 0;
}
