#include "parameters.h"

#include <array>
#include <string>
#include <variant>

#include "pare/pipeline/options.h"

namespace pare::pipeline {
namespace {

using engine::Parameters;
using Member = std::variant<double Parameters::*, int Parameters::*, bool Parameters::*, std::uint64_t Parameters::*>;

struct Field {
  std::string_view option;  // the option that sets it, or "" (named by `key` then)
  std::string_view key;     // for fields without an option
  Member member;
};

constexpr std::array kFields = {
    Field{"distance-to-plane", "", &Parameters::distance_to_plane},
    Field{"distance-to-edge", "", &Parameters::distance_to_edge},
    Field{"feature-angle", "", &Parameters::feature_angle},
    Field{"aspect-ratio", "", &Parameters::aspect_ratio},
    Field{"normal-variation", "", &Parameters::normal_variation},
    Field{"iterations", "", &Parameters::iterations},
    // note: the option is its negation (--no-normal-criterion); the report
    // says what the engine ran.
    Field{"", "normal_criterion", &Parameters::normal_criterion},
    Field{"", "flip_edges", &Parameters::flip_edges},
    Field{"target-triangles", "", &Parameters::target_triangles},
    Field{"initial-error", "", &Parameters::initial_error},
    Field{"error-increment", "", &Parameters::error_increment},
    Field{"max-error", "", &Parameters::max_error},
    Field{"", "sweeps_per_level", &Parameters::sweeps_per_level},
    Field{"", "accumulate_error", &Parameters::accumulate_error},
};

std::string key_of(const Field& f) {
  if (f.option.empty()) return std::string(f.key);
  std::string k(f.option);
  for (char& c : k)
    if (c == '-') c = '_';
  const OptionInfo* o = find_option(f.option);
  if (o && o->unit == "mm") k += "_mm";
  if (o && o->unit == "degrees") k += "_deg";
  return k;
}

}  // namespace

nlohmann::ordered_json parameters_to_json(const Parameters& p) {
  nlohmann::ordered_json j = nlohmann::ordered_json::object();
  for (const Field& f : kFields) std::visit([&](auto m) { j[key_of(f)] = p.*m; }, f.member);
  return j;
}

Parameters parameters_from_json(const nlohmann::json& j) {
  Parameters p;
  for (const Field& f : kFields)
    std::visit([&](auto m) { p.*m = j.at(key_of(f)).template get<std::remove_reference_t<decltype(p.*m)>>(); },
               f.member);
  return p;
}

}  // namespace pare::pipeline
