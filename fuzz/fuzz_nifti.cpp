// Fuzz target: read_volume_from_memory as VolumeFormat::Nifti.
// NIfTI-1 (.nii), and gzip-compressed (.nii.gz: a 1f 8b stream is inflated first).
#include <cstddef>
#include <cstdint>

#include "fuzz_common.h"
#include "pare/io/volume_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace pare;
  io::VolumeReadInfo info;
  Result<Volume> v =
      io::read_volume_from_memory(fuzz::bytes_of(data, size), io::VolumeFormat::Nifti, fuzz::kName, &info);
  if (v)
    fuzz::check_volume(v.value());
  else
    fuzz::check_error(v.status());
  return 0;
}
