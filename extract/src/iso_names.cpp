// Rules as data: each named isovalue is a row, its reason in docs/extract.md.
#include "pare/extract/iso_names.h"

#include <cstdio>

namespace pare::extract {
namespace {

constexpr NamedIso kNamed[] = {
    // The lower end of cancellous bone (+300 to +400 HU); cortical bone (+500 to +1900) is inside too.
    {"bone", 300, "bone, cancellous and cortical"},
    // Far above air (-1000 HU), below fat (-120 to -90 HU): the whole body outline, fat included.
    {"skin", -300, "the body outline (skin over fat)"},
    // Midway between fat (about -105 HU) and muscle (+35 to +55 HU): muscle and organs, not fat.
    {"soft-tissue", -30, "muscle and organs, without fat"},
};

std::string hu_text(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

}  // namespace

std::span<const NamedIso> named_isovalues() { return kNamed; }

const NamedIso* find_named_iso(std::string_view name) {
  for (const NamedIso& n : kNamed)
    if (n.name == name) return &n;
  return nullptr;
}

std::string named_iso_list() {
  std::string s;
  for (const NamedIso& n : kNamed) {
    if (!s.empty()) s += ", ";
    s.append(n.name).append(" (").append(hu_text(n.hu)).append(" HU)");
  }
  return s;
}

Result<double> resolve_named_iso(std::string_view name, const Volume& volume) {
  const NamedIso* n = find_named_iso(name);
  if (!n)
    return Status(ErrorCode::InvalidArgument,
                  "--iso " + std::string(name) + ": not a number and not a named CT value (" + named_iso_list() + ")");
  if (volume.hounsfield) return n->hu;
  std::string why = volume.modality.empty()
                        ? "the file does not say its values are Hounsfield units (NIfTI and NRRD never do)"
                        : "its modality is " + volume.modality + ", not CT, so its values are not Hounsfield units";
  return Status(ErrorCode::InvalidArgument, "--iso " + std::string(name) + " is a CT value (" + hu_text(n->hu) +
                                                " HU), but " + why + "; give a number instead, e.g. --iso " +
                                                hu_text(n->hu) + " if the values are HU");
}

}  // namespace pare::extract
