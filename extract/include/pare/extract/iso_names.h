// Named isovalues for CT, in Hounsfield units: `--iso bone` instead of a number.
// Values and their sources are in docs/extract.md ("Named isovalues").
//
// Contract:
// - A name stands for one HU value; it is only meaningful where the volume's
//   values are HU (Volume::hounsfield, set by the DICOM reader for CT). For any
//   other volume (MRI, or NIfTI/NRRD, which do not record units) a name is
//   refused (InvalidArgument) with a message that says why and gives the number.
#pragma once

#include <span>
#include <string>
#include <string_view>

#include "pare/core/status.h"
#include "pare/core/volume.h"

namespace pare::extract {

struct NamedIso {
  std::string_view name;
  double hu;
  std::string_view meaning;  // one line: what lies inside (value >= hu)
};

// The table, in a fixed order.
std::span<const NamedIso> named_isovalues();

// The entry for `name` (case-sensitive, as written in the table), or nullptr.
const NamedIso* find_named_iso(std::string_view name);

// "bone (300 HU), skin (-300 HU), soft-tissue (-30 HU)": for help texts and errors.
std::string named_iso_list();

// The HU value of `name` for `volume`, or InvalidArgument when the volume is not
// in HU or the name is unknown.
Result<double> resolve_named_iso(std::string_view name, const Volume& volume);

}  // namespace pare::extract
