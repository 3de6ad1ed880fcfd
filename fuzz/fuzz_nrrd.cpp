// Fuzz target: read_volume_from_memory as VolumeFormat::Nrrd.
// NRRD with an attached header: raw, ascii and gzip encodings (a detached data file is Unsupported in memory).
#include <cstddef>
#include <cstdint>

#include "fuzz_common.h"
#include "pare/io/volume_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace pare;
  io::VolumeReadInfo info;
  Result<Volume> v =
      io::read_volume_from_memory(fuzz::bytes_of(data, size), io::VolumeFormat::Nrrd, fuzz::kName, &info);
  if (v)
    fuzz::check_volume(v.value());
  else
    fuzz::check_error(v.status());
  return 0;
}
