// Fuzz target: read_dicom_from_memory over a folder of slices. The input is
// cut at each "PARE-SLICE" into up to 8 files (the seeds are series drawn so),
// so the sorting, spacing and consistency checks run, not only the parser.
// This is the reader pare runs: GDCM in its separate process, so an input on
// which GDCM aborts or crashes must come back as an error naming the file,
// never as a crash here. (Coverage counts pare's side only: the child's
// counters die with it, and Debian's GDCM is not instrumented anyway.)
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "fuzz_common.h"
#include "pare/io/dicom.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace pare;
  constexpr std::string_view kCut = "PARE-SLICE";
  const std::string_view all(reinterpret_cast<const char*>(data), size);
  std::vector<io::DicomMemoryFile> files;
  std::size_t at = 0;
  while (files.size() < 8) {
    const std::size_t cut = files.size() == 7 ? std::string_view::npos : all.find(kCut, at);
    const std::string_view part = all.substr(at, cut == std::string_view::npos ? std::string_view::npos : cut - at);
    files.push_back({std::string(fuzz::kName) + "/" + std::to_string(files.size()),
                     fuzz::bytes_of(reinterpret_cast<const std::uint8_t*>(part.data()), part.size())});
    if (cut == std::string_view::npos) break;
    at = cut + kCut.size();
  }
  io::DicomInfo info;
  io::DicomReadOptions options;
  options.file_timeout_seconds = 10;  // under libFuzzer's -timeout, so an overrun is pare's error, not a finding
  Result<Volume> v = io::read_dicom_from_memory(files, fuzz::kName, options, &info);
  if (v) fuzz::check_volume(v.value());
  else fuzz::check_error(v.status());
  return 0;
}
