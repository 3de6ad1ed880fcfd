// Vertex decimation: Schroeder, Zarge & Lorensen, "Decimation of Triangle
// Meshes" (1992), with the normal-variation criterion of Keeve et al.,
// "Adaptive Surface Data Compression", section 3. The driver runs the paper's
// phases for one vertex at a time, sweeping vertices in index order:
//   classify (3.3) -> normal test (3.3) -> distance criterion (3.4)
//   -> retriangulate (3.5, 3.6) -> update the rings
// and repeats sweeps (NUMBER OF ITERATIONS, or rising thresholds in target mode).
//
// Fixed-threshold mode is the paper's algorithm: index-order sweeps, each
// vertex tested against the six parameters. A vertex's last verdict is cached
// (its cost: the threshold it would need); a vertex is evaluated again only
// when a removal changed its fan (or, for one the normal test held, its
// neighbours' normals), so a sweep over vertices that cannot go yet costs a
// comparison each.
//
// Target mode removes the cheapest vertex first, from a heap on the cost
// (the level at which the vertex could go), as vtkDecimatePro orders its
// removals. Two things differ from the fixed mode, both where the paper is
// silent on reaching a target:
//  - Every threshold follows the level. The feature and normal variation
//    angles grow in proportion to the level beyond the quality's distance
//    (twice the distance allows twice the angle), and so does the aspect
//    ratio; a vertex held by an angle is held only while cheaper ones exist
//    (vtkDecimate scheduled its feature angle the same way).
//  - The error is measured, not bounded: every removed vertex stays attached
//    to the nearest triangle of the patch that replaced it (Klein, Liebich &
//    Strasser, "Mesh reduction with error control", 1996), and a removal
//    costs the root of the summed squared distances of the attached original
//    vertices to the new triangles. The accumulated bound overstated error
//    where removals pile up, and held back exactly the flat regions that
//    should go first. The sum, not the largest distance, is the quadric
//    decimators' idea on exact points: a patch that has absorbed many points
//    grows dear, so the removals spread over the surface rather than
//    flattening one region down to the level. Against the largest distance
//    at 8.5:1 it cut the mean distance by 15-21% on four MRI surfaces (the
//    scalp 0.0384 -> 0.0304 mm) and moved the normal deviation by -1.2 to
//    +0.6 degrees; the Hausdorff distance rose (0.36 -> 0.43 mm on the scalp).
//    The root of the sum is at least the largest distance, so the level
//    still bounds every point. Keyed by 3/4 of the largest plus 1/4 of the
//    points' mean distance instead, a cortex and the scalp came out with 3%
//    and 6% more mean distance than the largest alone.
//  - The other direction joins the sum: the new triangles are sampled at
//    their centroids and new edges' midpoints, and each sample's squared
//    distance to the fan they replace is added (new_surface_error2).
//  - A fan from each loop vertex may fill the hole, and is tried first; its
//    cost is weighed by how far its triangles turn from the ones they
//    replace (kFanTurnShare). That is target mode's normal criterion: it
//    measures what a removal does to the normals, where Keeve's test looks
//    at the vertex normals around it. The split planes' fill (3.5) is
//    measured where no fan fits or the best fan turns (target_fill).
//  - After each level, an edge whose other diagonal lies nearer the attached
//    points is swapped (Parameters::flip_edges): vertices stay where they
//    are and the topology stays as it is.
// Levels run through Decimator::run_level, which engine::Stepper exposes so
// chunks can share one schedule.
#include "pare/engine/decimate.h"

#include <chrono>
#include <cmath>
#include <limits>
#include <memory>

#include "classify.h"
#include "heap.h"
#include "pare/core/large_vector.h"
#include "retriangulate.h"
#include "state.h"

namespace pare::engine {
namespace {

constexpr float kNever = std::numeric_limits<float>::infinity();
constexpr double kPi = 3.14159265358979323846;

enum VertexFlag : std::uint8_t {
  kDead = 1,    // removed, or never used by a triangle
  kLocked = 2,  // the caller's lock: never removed
  kDirty = 4,   // neighbourhood changed since the cached cost was computed
  kTwin = 8,    // its last classification found a neighbour at the same point (onto_twin)
};

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// What one evaluation concluded.
// Held: a CORNER at this level's feature angle, until a higher level.
// Candidate: passed every test short of retriangulation (internal to evaluate).
enum class Verdict : std::uint8_t { Removed, Never, Held, TooFar, Normal, NoSplit, Topology, Candidate };

constexpr std::uint32_t kNoPoint = 0xFFFFFFFFu;
constexpr std::uint8_t kNoHint = 0xFF, kSplitFill = 0xFE;

// note: a fan is a half-edge collapse, and on the voxel staircase of a
// Marching Cubes surface the collapse with the smallest attached distance
// often lays a triangle across the steps, at a steep angle to the triangles
// it replaces. Weighing that turn cut the mean distance by 7.5% and the
// normal deviation by 1.2 degrees on a scalp at 8.5:1, and 2% and 0.9
// degrees on a cortex. It is target mode's form of the normal criterion;
// half the normal variation angle (30 degrees by default) was the best of
// 20, 30 and 45 measured; as a veto, or on the split fill too, it cost mean
// distance. A weight on every turn, 1 + 20 (1 - cos), on the split fill too,
// helps at mild ratios (at 3.5:1 the scalp's mean distance -31% and normal
// deviation -1.1 degrees, a cortex's -10% and -0.6) but not on a third MRI
// surface (+3% mean) nor on a model with sharp edges (Wuson, +44%), and
// costs mean distance from 5:1 on (3-12% at 5:1 and 6:1 on the three MRI
// surfaces); fading it out as the level rises still cost 1-14% at 8.5:1: the
// vertices it keeps early are the wrong ones to have left later.
constexpr double kFanTurnShare = 0.5;

// note: a swap is refused when it makes the two triangles' crease sharper
// than it was and sharper than this share of the normal variation angle (45
// degrees by default). At 8.5:1 on two cortices, against no limit: mean
// distance within 0.8%, normal deviation 0.4-0.6 degrees lower; 30 degrees
// cost one of them 1.5% of mean distance, 60 gave up 0.06-0.14 degrees.
constexpr double kFlipCreaseShare = 0.75;

// note: a removal changes its loop vertices' fans, and their keys were the
// plane distance alone, far below the measured cost: each came up soon after
// and was measured to be kept again, 2.6 verdicts "too far" per
// removal on the scalp at 8.5:1. Most costs rise when a neighbour goes (its
// points join the fan); about a quarter fall. Keeping 0.7 of the last measured
// distance cut the evaluations that kept a vertex by 17-21% on four MRI
// surfaces at 3.5, 8.5 and 20:1, for -2% to +0.8% of mean distance; keeping
// 0.7 of a held corner's angle level as well cut the evaluations that did not
// end in a removal or a distance (mostly corners held again) from 547k to
// 325k on the scalp at 8.5:1, at the same mean. The whole cost (a
// stale key) cost 8% of mean distance on a cortex at 8.5:1, 0.8 cost 1-1.6%,
// and the whole angle level 3% on the scalp.
constexpr double kStaleKeyShare = 0.7;

// new_surface_error2's weight of a new triangle's centroid against an edge's midpoint.
constexpr double kCentroidWeight = 2.0;

// The smallest float at or above x: a vertex kept at cost x comes back at a
// level that admits x. note: float(x) may round below x, and the vertex
// came back to be kept again at the same level (4% of the evaluations on
// the scalp at 8.5:1).
float key_at_least(double x) {
  float f = float(x);
  if (double(f) < x) f = std::nextafter(f, kNever);
  return f;
}

double cos_degrees(double deg) {
  // note: at 180 degrees or more nothing may exceed the angle; -2 is below
  // any rounded dot product of unit vectors.
  return deg >= 180.0 ? -2.0 : std::cos(deg * kPi / 180.0);
}

class Decimator {
 public:
  Decimator(const Input& in, const Parameters& p) : in_(in), p_(p) {
    cos_feature_ = std::cos(p.feature_angle * kPi / 180.0);
    cos_normal_ = std::cos(p.normal_variation * kPi / 180.0);
    min_ratio_ = p.aspect_ratio > 0 ? 1.0 / p.aspect_ratio : 0.0;
    fan_turn_degrees_ = p.normal_criterion ? std::max(kFanTurnShare * p.normal_variation, 1e-3) : 0.0;
    cos_fan_turn_ = std::cos(fan_turn_degrees_ * kPi / 180.0) + 1e-9;
    flip_crease_degrees_ = p.normal_criterion ? kFlipCreaseShare * p.normal_variation : 180.0;
  }

  Output run(const ProgressFn& progress, const CancelToken* cancel);
  void start(double initial_level);
  std::uint64_t run_level(double level, std::uint64_t stop_at, const ProgressFn& progress, const CancelToken* cancel,
                          const Stepper::LiveFn& live = {});
  Output finish();
  std::uint64_t live_triangles() const { return m_.live_triangles; }
  double next_candidate_cost() const;

 private:
  void build();
  void classify_all(double level);
  Verdict screen(VertexIndex v, double level, double& d, double& carried);
  double attached_error2();
  void keep_assignment();
  void restore_assignment();
  double best_fill(double d);
  bool fan_fill(std::size_t j, std::vector<VertexIndex>& out, double& turn) const;
  bool fan_edges_free(std::size_t j) const;
  double hinted_fill(VertexIndex v, double d, double min_ratio);
  Verdict target_fill(VertexIndex v, double level, double d, double min_ratio, double& e);
  void relink_points();
  void rekey(VertexIndex u);
  double plane_distance(VertexIndex v) const;
  void pop_and_evaluate(double cap);
  void prefetch_next(int stage);
  void prefetch_loop(int stage) const;
  void record(VertexIndex v, Verdict r);
  void add_plane(const VertexIndex* corners, double sign);
  void refresh_normal(VertexIndex v);
  // Vertex normals serve the paper's normal test alone (fixed thresholds).
  bool keeps_normals() const { return p_.normal_criterion && !target_mode_; }
  bool plane_too_far(VertexIndex v, double level);
  double new_edge_distance2(double budget);
  double new_surface_error2();
  void prepare_fan_measure();
  bool new_edge_once(std::size_t ia, std::size_t ib) const;
  void sweep(double threshold, std::uint64_t target, const ProgressFn& progress, const CancelToken* cancel,
             double progress_base, double progress_span);
  Verdict evaluate(VertexIndex v, double threshold);
  // note: not inlined: it is rare, and evaluate() is the hot loop's body.
  [[gnu::noinline]] bool onto_twin(VertexIndex v);
  // The fan just classified has a loop vertex at v's point.
  bool has_twin(VertexIndex v) const {
    if (fan_.cls == VertexClass::Complex) return false;
    const Vec3 p = m_.pos(v);
    for (const Vec3& q : fan_.pts)
      if (same_point(q, p)) return true;
    return false;
  }
  void apply(VertexIndex v, float cost);
  Output compact();
  void flip_all(bool before_target);
  bool try_flip(TriIndex t, int j, bool before_target);
  void note_peak();
  void count_kept();

  double plane_threshold(double level) const { return target_mode_ ? level : p_.distance_to_plane; }
  double edge_threshold(double level) const { return target_mode_ ? level : p_.distance_to_edge; }
  // Target mode: how much the angles and the aspect ratio are relaxed at a level.
  double relax(double level) const { return target_mode_ && level > angle_ref_ ? level / angle_ref_ : 1.0; }
  // The level at which an angle of `deg` comes within a limit of `base` degrees.
  double level_for_angle(double deg, double base) const {
    return angle_ref_ * std::max(1.0, deg / std::max(base, 1e-9)) * (1.0 + 1e-6);
  }
  double carried_in(VertexIndex v) const { return carried_.empty() ? 0.0 : double(carried_[v]); }

  const Input in_;  // spans only: the Stepper may outlive the caller's Input object
  const Parameters p_;
  bool target_mode_ = false;
  double cos_feature_ = 0, cos_normal_ = 0, min_ratio_ = 0;
  double fan_turn_degrees_ = 0;         // 0: fans are not weighed by their turn
  double cos_fan_turn_ = 2.0;           // a fan turning less (a larger cosine) costs 1
  double flip_crease_degrees_ = 180.0;  // a swap may not sharpen a crease past this

  MeshState m_;
  // note: what the removal loop reads and writes of a vertex, side by side:
  // as separate arrays they were a cache miss each on every neighbour a
  // removal re-keys.
  struct VertexState {
    float cost = 0;   // lower bound of the threshold at which the vertex can go
    float error = 0;  // accumulated error bound carried by the vertex
    std::uint8_t flags = kDirty;
    VertexClass cls = VertexClass::Complex;  // the class found by the last evaluation
    Verdict verdict = Verdict::TooFar;       // the last evaluation's verdict
    // Target mode: which fill won the vertex's last evaluation that kept it
    // (kSplitFill, or the loop position a fan starts from), while its fan is
    // unchanged; kNoHint once a removal changes the fan.
    std::uint8_t hint = kNoHint;
    // Target mode: new_surface_error2 of the hinted fill, while the hint holds.
    float samples = 0;
  };
  LargeVector<VertexState> vs_;
  LargeVector<float> normal_;  // cached unit vertex normals, 3 per vertex
  // Per vertex, the sums that define its average plane (3.4) over its current
  // triangles: sum of cross products (2 x area x normal), sum of corner sums
  // weighted by |cross|, and sum of |cross|. Kept up to date by apply().
  struct PlaneSums {
    Vec3 n, c;
    double w = 0;
  };
  LargeVector<PlaneSums> plane_;
  Stats stats_;

  // Target mode.
  VertexHeap heap_;                 // live, unlocked vertices with a finite cost
  double angle_ref_ = 1.0;          // mm: the level up to which the angles hold as given
  double watermark_ = 0;            // the highest level a removal has reached
  std::span<const float> carried_;  // Input::carried_error, or empty
  // The removed vertices attached to each triangle slot, as singly linked
  // lists through the (dead) vertices, from the slot's head (MeshState::head):
  // Klein et al.'s exact error.
  LargeVector<std::uint32_t> pt_next_;  // per vertex
  struct Attached {
    VertexIndex v;
    std::uint32_t tri;  // index of the nearest new triangle
  };
  Scratch<Attached> attached_;
  Scratch<double> attached_xyz_;    // their positions: all x, then all y, then all z
  Scratch<double> best2_;           // each point's squared distance to its nearest new triangle
  Scratch<std::uint64_t> nearest_;  // and that triangle
  struct Sample {
    Vec3 at;
    double weight;
  };
  Scratch<Sample> samples_;                    // new_surface_error2's points on the new triangles
  Scratch<double> sample_xyz_;                 // their positions, in columns as attached_xyz_
  VertexIndex attached_for_ = kInvalidVertex;  // the fan attached_ was gathered for
  Scratch<PreparedTriangle> tri_pts_;          // the new triangles
  Scratch<PreparedTriangle> fan_prep_;         // the fan's triangles, for the new surface's samples
  Scratch<std::uint32_t> corner_slot_;         // loop position of each new triangle's corners
  int winner_ = -1;                            // best_fill's winner: -1 the split fill, else the fan's loop position
  double winner_turn_ = 1.0;                   // the winning fan's turn factor (fan_fill)
  std::vector<VertexIndex> best_tris_, fan_tris_;
  std::vector<std::uint32_t> best_nearest_;  // the winning fill's nearest triangle of each attached point
  Scratch<MeshState::GridPoint> loop_q_;     // the loop vertices on the output grid, when there is one
  Scratch<std::uint32_t> flip_pts_;          // the points attached to the two triangles of a flip
  Scratch<double> flip_xyz_;                 // their positions, in columns
  Scratch<double> flip_old_, flip_new_;      // their squared distances before and after the flip
  Scratch<std::uint64_t> flip_near_;         // and which new triangle is nearer
  // Per slot: its triangle changed since the last swap pass (or waits in
  // the pass's queue), so its edges are worth another look.
  LargeVector<std::uint8_t> flip_mark_;
  std::vector<TriIndex> flip_queue_;

  Fan fan_;
  ClassifyScratch scratch_;
  Retriangulator retri_;
  std::uint64_t removed_in_sweep_ = 0;
  int pf_stage_ = 0;  // the last prefetch_next stage of this evaluation
  std::size_t peak_bytes_ = 0;
  std::uint64_t input_tris_ = 0;
};

void Decimator::build() {
  const std::size_t nv = in_.positions.size() / 3;
  m_.positions = in_.positions.data();
  m_.locked = in_.locks_are_seams && !in_.locked.empty() ? in_.locked.data() : nullptr;
  m_.grid = p_.output_grid.inverse_step > 0 ? &p_.output_grid : nullptr;
  m_.load_triangles(in_.triangles, kNoPoint);
  m_.rings.build(in_.triangles, nv);
  m_.start_neighbour_bits(nv);
  m_.live_triangles = m_.slots();
  vs_.assign(nv, VertexState{});
  if (in_.carried_error.size() == nv)
    for (std::size_t v = 0; v < nv; ++v) vs_[v].error = in_.carried_error[v];
  if (target_mode_) {
    if (in_.carried_error.size() == nv) carried_ = in_.carried_error;
    heap_.reset(nv);
    pt_next_.assign(nv, kNoPoint);
    if (p_.flip_edges) flip_mark_.assign(m_.slots(), 0);
  }
  if (keeps_normals()) normal_.assign(3 * nv, 0.0f);
  plane_.assign(nv, PlaneSums{});
  for (std::size_t t = 0; t < m_.slots(); ++t) add_plane(m_.corners(TriIndex(t)), 1.0);
  std::vector<std::uint32_t> valence;
  if (m_.rings.overfull()) {
    valence.assign(nv, 0);
    for (VertexIndex v : in_.triangles) ++valence[v];
  }
  for (std::size_t v = 0; v < nv; ++v) {
    if (m_.rings.size(VertexIndex(v)) == 0) vs_[v].flags = kDead;
    if (!in_.locked.empty() && in_.locked[v]) vs_[v].flags |= kLocked;
    // note: a vertex with more triangles than a ring holds keeps a truncated
    // ring; locking it keeps every decision around it exact.
    if (!valence.empty() && m_.rings.truncated(VertexIndex(v), valence[v])) vs_[v].flags |= kLocked;
  }
  // An earlier pass's removed vertices rejoin the lists of the triangles
  // they were attached to.
  const std::size_t slots = m_.slots();
  if (target_mode_ && in_.attached_to.size() == nv)
    for (std::size_t v = 0; v < nv; ++v)
      if ((vs_[v].flags & kDead) && in_.attached_to[v] < slots) {
        pt_next_[v] = m_.head(in_.attached_to[v]);
        m_.head(in_.attached_to[v]) = std::uint32_t(v);
        if (!flip_mark_.empty()) flip_mark_[in_.attached_to[v]] = 1;
      }
}

// Normals first (the normal test reads the neighbours'), then every vertex is
// screened at the first threshold. A vertex the screen rejects keeps that
// verdict until a removal touches it, so the first sweep evaluates only the
// candidates: the result is the same, and most vertices are classified once.
void Decimator::classify_all(double level) {
  const std::size_t nv = vs_.size();
  for (std::size_t v = 0; v < nv; ++v)
    if (keeps_normals() && !(vs_[v].flags & kDead)) refresh_normal(VertexIndex(v));
  for (std::size_t v = 0; v < nv; ++v) {
    if (vs_[v].flags & kDead) continue;
    if (vs_[v].flags & kLocked) {
      ++stats_.initial_classes[std::size_t(classify(m_, VertexIndex(v), cos_feature_, fan_, scratch_))];
      continue;
    }
    double d = 0, carried = 0;
    const Verdict r = screen(VertexIndex(v), level, d, carried);
    ++stats_.initial_classes[std::size_t(fan_.cls)];
    if (has_twin(VertexIndex(v))) vs_[v].flags |= kTwin;
    if (target_mode_) {
      // note: a candidate's key is its distance criterion, a lower bound of
      // the removal's error; the exact error is measured when it comes up.
      if (r == Verdict::Candidate) vs_[v].cost = key_at_least(std::max(d, carried));
      if (vs_[v].flags & kTwin) vs_[v].cost = 0;
      record(VertexIndex(v), r);
      if (vs_[v].cost < kNever) heap_.update(VertexIndex(v), vs_[v].cost);
      continue;
    }
    if (r == Verdict::Candidate) continue;  // stays dirty: the first sweep retriangulates it
    record(VertexIndex(v), r);
    vs_[v].flags &= std::uint8_t(~kDirty);
  }
}

void Decimator::add_plane(const VertexIndex* k, double sign) {
  const Vec3 a = m_.pos(k[0]), b = m_.pos(k[1]), c = m_.pos(k[2]);
  const Vec3 cr = cross(b - a, c - a);
  const double w = length(cr);
  const Vec3 n = cr * sign, cw = (a + b + c) * (w * sign);
  for (int j = 0; j < 3; ++j) {
    PlaneSums& s = plane_[k[j]];
    s.n += n;
    s.c += cw;
    s.w += w * sign;
  }
}

void Decimator::refresh_normal(VertexIndex v) {
  const Vec3 n = normalized(plane_[v].n);
  normal_[3 * std::size_t(v)] = float(n.x);
  normal_[3 * std::size_t(v) + 1] = float(n.y);
  normal_[3 * std::size_t(v) + 2] = float(n.z);
}

// note: the distance test of a vertex that was SIMPLE, from its running plane
// sums and without walking its fan. Most re-evaluations after a neighbour's
// removal end here, at a fraction of a classification's cost. Passing it
// proves nothing (the full evaluation follows); failing it keeps the vertex
// with its cost, exactly as the full evaluation would unless the removal made
// it an INTERIOR_EDGE, COMPLEX or CORNER vertex, and then it is only seen
// again later, when the threshold reaches that cost.
double Decimator::plane_distance(VertexIndex v) const {
  const PlaneSums& s = plane_[v];
  const double nl = length(s.n);
  if (!(nl > 0) || !(s.w > 0)) return 0.0;
  const Vec3 centroid = s.c * (1.0 / (3.0 * s.w));
  return std::abs(dot(s.n, m_.pos(v) - centroid)) / nl;
}

bool Decimator::plane_too_far(VertexIndex v, double level) {
  const double d = plane_distance(v);
  const double carried = p_.accumulate_error ? double(vs_[v].error) : 0.0;
  if (d + carried <= plane_threshold(level)) return false;
  vs_[v].cost = float(d + carried);
  return true;
}

// Counts a verdict; the evaluation that reached it has set the vertex's cost.
void Decimator::record(VertexIndex v, Verdict r) {
  vs_[v].verdict = r;
  switch (r) {
    case Verdict::Removed:
    case Verdict::Candidate:
    case Verdict::Never:
    case Verdict::Held: break;
    case Verdict::TooFar: ++stats_.rejected_distance; break;
    case Verdict::Normal: ++stats_.rejected_normal; break;
    case Verdict::NoSplit: ++stats_.rejected_triangulation; break;
    case Verdict::Topology: ++stats_.rejected_topology; break;
  }
}

// The level at which a CORNER's feature edges come down to two (INTERIOR_EDGE)
// or none (SIMPLE), read off the dihedral angles of its closed fan.
static double corner_angle(const Fan& fan, double feature_angle) {
  const std::size_t n = fan.tris.size();
  double a1 = 0, a2 = 0, a3 = 0;  // the three largest dihedral angles, degrees
  int above = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t h = i == 0 ? n - 1 : i - 1;
    const double l = fan.tri_len[h] * fan.tri_len[i];
    if (!(l > 0)) continue;
    const double a = std::acos(std::clamp(dot(fan.tri_cross[h], fan.tri_cross[i]) / l, -1.0, 1.0)) * 180.0 / kPi;
    if (a > feature_angle) ++above;
    if (a > a1) {
      a3 = a2;
      a2 = a1;
      a1 = a;
    } else if (a > a2) {
      a3 = a2;
      a2 = a;
    } else if (a > a3) {
      a3 = a;
    }
  }
  // From three or more feature edges, two remain once the angle passes the
  // third largest (unless the second ties it); from one, none remain past it.
  return above >= 3 && a2 > a3 ? a3 : a1;
}

// Classification (3.3), the normal test and the distance criterion (3.4):
// every verdict short of retriangulating. On Candidate, `d` is the distance
// criterion's value and `carried` the error the vertex already carries.
Verdict Decimator::screen(VertexIndex v, double level, double& d, double& carried) {
  const double relaxed = relax(level);
  const VertexClass c =
      classify(m_, v, relaxed == 1.0 ? cos_feature_ : cos_degrees(p_.feature_angle * relaxed), fan_, scratch_);
  vs_[v].cls = c;
  if (c == VertexClass::Complex || (c == VertexClass::Corner && !target_mode_)) {
    vs_[v].cost = kNever;
    return Verdict::Never;
  }
  if (c == VertexClass::Corner) {
    vs_[v].cost = float(level_for_angle(corner_angle(fan_, p_.feature_angle * relaxed), p_.feature_angle));
    return Verdict::Held;
  }

  // Keeve's normal criterion: keep the vertex if its normal and any
  // neighbour's differ by more than NORMAL VARIATION ANGLE.
  // note: in target mode the criterion is measured on the fill instead (how
  // far its triangles turn from the ones they replace: fan_fill). Weighing
  // the cost by the vertex normals' angle as well cost 5% in mean distance
  // on two cortices at 8.5:1 (and 0.24 mm of Hausdorff distance on one), and
  // did not improve their normals: on the voxel steps of a Marching Cubes
  // surface neighbouring vertex normals differ by up to 90 degrees anywhere.
  if (p_.normal_criterion && !target_mode_) {
    const Vec3 nv = fan_.normal;
    for (VertexIndex u : fan_.loop) {
      const float* nu = &normal_[3 * std::size_t(u)];
      if (nv.x * nu[0] + nv.y * nu[1] + nv.z * nu[2] < cos_normal_) {
        vs_[v].cost = kNever;
        return Verdict::Normal;
      }
    }
  }

  // 3.4: SIMPLE by distance to the average plane, INTERIOR_EDGE and BOUNDARY
  // by distance to the line through the feature-edge or boundary neighbours.
  const Vec3 p = m_.pos(v);
  double limit;
  if (c == VertexClass::Simple) {
    d = std::abs(dot(fan_.normal, p - fan_.centroid));
    limit = plane_threshold(level);
  } else {
    const std::size_t ia = c == VertexClass::Boundary ? 0 : std::size_t(fan_.feature[0]);
    const std::size_t ib = c == VertexClass::Boundary ? fan_.loop.size() - 1 : std::size_t(fan_.feature[1]);
    d = distance_to_line(p, fan_.pts[ia], fan_.pts[ib]);
    limit = edge_threshold(level);
  }
  if (target_mode_) {
    // The error measured in this pass; `carried` holds an earlier pass's.
    carried = carried_in(v);
    if (std::max(d, carried) > limit) {
      vs_[v].cost = key_at_least(std::max(d, carried));
      return Verdict::TooFar;
    }
    return Verdict::Candidate;
  }
  carried = p_.accumulate_error ? double(vs_[v].error) : 0.0;
  if (d + carried > limit) {
    vs_[v].cost = float(d + carried);
    return Verdict::TooFar;
  }
  return Verdict::Candidate;
}

Verdict Decimator::evaluate(VertexIndex v, double level) {
  attached_for_ = kInvalidVertex;  // a new fan: its points are gathered afresh
  double d = 0, carried = 0;
  const VertexClass class_before = vs_[v].cls;
  const Verdict screened = screen(v, level, d, carried);
  if (target_mode_) prefetch_next(1);
  if (has_twin(v)) [[unlikely]] {
    vs_[v].flags |= kTwin;
    if (onto_twin(v)) return Verdict::Removed;
  } else {
    vs_[v].flags &= std::uint8_t(~kTwin);
  }
  if (screened != Verdict::Candidate) return screened;
  if (target_mode_) prefetch_loop(0);
  if (m_.grid) {
    loop_q_.clear();
    for (VertexIndex u : fan_.loop) loop_q_.push_back(m_.snapped(u));
  }
  const VertexClass c = fan_.cls;
  const Vec3 p = m_.pos(v);
  const double limit = c == VertexClass::Simple ? plane_threshold(level) : edge_threshold(level);
  const double relaxed = relax(level);

  double e = std::numeric_limits<double>::infinity();
  // note: a relaxed feature angle can change the class, and with it which fills are allowed.
  bool hinted = false;
  if (target_mode_ && vs_[v].hint != kNoHint && c == class_before) {
    e = hinted_fill(v, d, min_ratio_ / relaxed);
    hinted = e < std::numeric_limits<double>::infinity();
  }
  if (target_mode_) vs_[v].hint = kNoHint;
  if (!(e < std::numeric_limits<double>::infinity())) {
    if (target_mode_) {
      const Verdict r = target_fill(v, level, d, min_ratio_ / relaxed, e);
      if (r != Verdict::Candidate) return r;
    } else {
      const Retri r = retri_.run(m_, fan_, min_ratio_ / relaxed);
      if (r != Retri::Ok) {
        vs_[v].cost = kNever;
        return r == Retri::Topology || r == Retri::Blocked ? Verdict::Topology : Verdict::NoSplit;
      }
    }
  }

  if (target_mode_) {
    e = std::max(e, carried);
  } else {
    // Schroeder's implementation: the error of the removal is how far the
    // vertex ends up from the new triangles, which can exceed its plane
    // distance.
    const auto& nt = retri_.triangles();
    double d2 = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < nt.size(); i += 3)
      d2 = std::min(d2, distance2_to_triangle(p, m_.pos(nt[i]), m_.pos(nt[i + 1]), m_.pos(nt[i + 2])));
    e = std::max(d, std::sqrt(d2)) + carried;
  }
  // note: the new triangles can also leave the old surface between the
  // vertices, across a fold the fan covered. In fixed-threshold mode the
  // midpoints of the new edges (the split lines, and a boundary's closing
  // edge), where they leave it most, count by their largest distance to the
  // old fan. In target mode the new surface is sampled and the samples' sum
  // joins the attached points' (new_surface_error2): the points measure the
  // old surface against the new, the samples the new against the old, as
  // the two-sided meter does. A hinted fill is the one measured last time on
  // the same fan, so its samples' sum is too.
  // note: in target mode the whole cost is the key of a vertex kept by it: a
  // key without the new edges' part, or with only the part that passed the
  // level, brought the vertex back to be kept again.
  double samples = 0;
  if (target_mode_) {
    prefetch_next(2);
    prefetch_loop(1);
    samples = hinted ? double(vs_[v].samples) : new_surface_error2();
    e = std::sqrt(e * e + samples);
  } else if (e <= limit)
    e = std::max(e, std::sqrt(new_edge_distance2(limit - carried)) + carried);
  if (e > limit) {
    vs_[v].cost = key_at_least(e);
    if (target_mode_) {
      vs_[v].hint = winner_ < 0 ? kSplitFill : winner_ < kSplitFill ? std::uint8_t(winner_) : kNoHint;
      vs_[v].samples = float(samples);
    }
    return Verdict::TooFar;
  }
  apply(v, float(e));
  return Verdict::Removed;
}

// A vertex at the same point as a loop vertex (its twin) goes onto it,
// whatever its class and distances, if the fan from there is allowed: that
// fill is the surface as it was without the zero-area triangles between the
// two, so it changes nothing a measure sees, and the zero-length edge goes.
// note: measured like any other removal, a pair whose points had gathered
// from other removals cost more than the last level, and a few dozen
// zero-area triangles stayed in a 3.1M-triangle crop of a 0.125 mm scalp at
// 8.5:1. A vertex found with a twin (kTwin) comes up first after a change
// (key 0), and every sweep of fixed thresholds tries it.
bool Decimator::onto_twin(VertexIndex v) {
  const Vec3 p = m_.pos(v);
  const std::size_t k = fan_.loop.size();
  if (m_.grid) {  // fan_fill's flat triangles on the output grid
    loop_q_.clear();
    for (VertexIndex u : fan_.loop) loop_q_.push_back(m_.snapped(u));
  }
  for (std::size_t j = 0; j < k; ++j) {
    if (!same_point(fan_.pts[j], p)) continue;
    // On a boundary only the fan from an end is the collapse onto it.
    if (!fan_.closed && j != 0 && j + 1 != k) continue;
    if (fan_.closed && k == 3 && Retriangulator::tetrahedron(m_, fan_)) continue;
    double w = 1.0;
    if (!fan_fill(j, fan_tris_, w) || !fan_edges_free(j)) continue;
    retri_.mutable_triangles().assign(fan_tris_.begin(), fan_tris_.end());
    winner_ = int(j);
    if (target_mode_) attached_error2();  // each point's nearest new triangle, for relink_points
    // The vertex's own bound passes to its loop, as a removal's would.
    apply(v, vs_[v].error);
    return true;
  }
  return false;
}

// The points' columns are padded to a multiple of this (copies of the first
// point, measured and ignored): a loop of fewer points than a vector holds
// runs without the vector instructions. 4 and 8 took the same time here.
constexpr std::size_t kPointBlock = 4;
std::size_t padded(std::size_t n) { return (n + kPointBlock - 1) / kPointBlock * kPointBlock; }

// Points in columns for PreparedTriangle::closer: all x, then all y, then
// all z, each padded (padded()) with the first point; at(j) is point j.
// Returns the padded count.
template <class At>
std::size_t fill_columns(Scratch<double>& xyz, std::size_t count, At at) {
  const std::size_t m = padded(count);
  xyz.resize(3 * m);
  for (std::size_t j = 0; j < m; ++j) {
    const Vec3 q = at(j < count ? j : 0);
    xyz[j] = q.x;
    xyz[m + j] = q.y;
    xyz[2 * m + j] = q.z;
  }
  return m;
}

// Klein et al.'s points: the vertex and every original vertex attached to the
// fan go to their nearest new triangle; returns the sum of their squared
// distances. Each point's nearest triangle is kept in attached_, so
// relink_points() needs no measure of its own.
// note: every point is measured against every new triangle, in blocks the
// compiler vectorises (PreparedTriangle::closer), and no measure stops
// early: on the scalp at 8.5:1 this took 0.93 of the engine's time of the
// point-by-point search it replaced (the last point's nearest triangle
// first, planes no nearer passed over, a losing fill given up once its sum
// passed the best), and 0.82 with new_surface_error2's samples measured the
// same way; giving up after the worst point of the last fill, measured
// alone, made it 2% slower.
double Decimator::attached_error2() {
  const auto& nt = retri_.triangles();
  const std::size_t k = nt.size() / 3;
  tri_pts_.resize(k);
  for (std::size_t i = 0; i < k; ++i)
    tri_pts_[i] = PreparedTriangle(m_.pos(nt[3 * i]), m_.pos(nt[3 * i + 1]), m_.pos(nt[3 * i + 2]));
  // note: the fills of one fan share their points; they are gathered once,
  // as columns of coordinates for PreparedTriangle::closer.
  if (attached_for_ != fan_.centre) {
    attached_.clear();
    attached_.push_back({fan_.centre, 0});
    for (TriIndex t : fan_.tris)
      for (std::uint32_t q = m_.head(t); q != kNoPoint; q = pt_next_[q]) attached_.push_back({q, 0});
    fill_columns(attached_xyz_, attached_.size(), [&](std::size_t j) { return m_.pos(attached_[j].v); });
    attached_for_ = fan_.centre;
  }
  if (k == 0) return std::numeric_limits<double>::infinity();  // no fill: nothing may go
  const std::size_t n = attached_.size(), m = padded(n);
  const double* xs = attached_xyz_.data();
  const double *ys = xs + m, *zs = ys + m;
  best2_.resize(m);
  nearest_.resize(m);
  std::fill(best2_.begin(), best2_.end(), std::numeric_limits<double>::infinity());
  for (std::size_t i = 0; i < k; ++i) tri_pts_[i].closer(i, xs, ys, zs, m, best2_.data(), nearest_.data());
  double sum = 0;
  for (std::size_t j = 0; j < n; ++j) {
    attached_[j].tri = std::uint32_t(nearest_[j]);
    sum += best2_[j];
  }
  return sum;
}

// Target mode's fill of v's hole, with its error in `e`: the fans first
// (best_fill), then the split planes' fill (3.5) where it may do better: where
// no fan fits, or where the best fan turns from the triangles it replaces
// and pays for it (fan_fill's factor). The split fill wins only below the
// fan. Returns Candidate, or the verdict that keeps v.
// note: the split fill measured first, for every hole, won by more than 5%
// in 9% of the evaluations on the scalp at 8.5:1 (and tied a fan in 30%),
// and its planes and measure were a fifth of the engine's time. Fans alone
// were 19% faster but cost 1-4% of mean distance (cortex A 8.5:1 0.0679
// against 0.0672, the scalp 3.5:1 0.00342 against 0.00328); trying the split
// fill also after a fan that turns keeps what it was for, where fans cut
// across a curved surface. Against the split fill measured first: 0.93 of the
// engine's time on the scalp at 8.5:1, the mean distance within -0.5% and
// +1.5% on four MRI surfaces at 2 to 20:1, 9-15% lower on a model with sharp
// edges (Wuson).
Verdict Decimator::target_fill(VertexIndex v, double level, double d, double min_ratio, double& e) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  if (Retriangulator::blocked(m_, fan_)) {
    vs_[v].cost = kNever;
    return Verdict::Topology;
  }
  e = best_fill(d);
  if (e < kInf) {
    if (!(winner_turn_ > 1.0) || !(d < e)) return Verdict::Candidate;
    const int fan_winner = winner_;  // best_fill left its triangles in best_tris_ too
    if (retri_.run(m_, fan_, min_ratio) == Retri::Ok) {
      const double split = std::max(d, std::sqrt(attached_error2()));
      if (split < e) {
        winner_ = -1;
        e = split;
        return Verdict::Candidate;
      }
    }
    // The fan stays: its triangles and its points' nearest triangles.
    winner_ = fan_winner;
    retri_.mutable_triangles().assign(best_tris_.begin(), best_tris_.end());
    restore_assignment();
    return Verdict::Candidate;
  }
  // note: no fan fits (each would fold or make an existing edge); the split
  // planes may still fill the hole.
  const Retri r = retri_.run(m_, fan_, min_ratio);
  if (r == Retri::Ok) {
    e = std::max(d, std::sqrt(attached_error2()));
    return Verdict::Candidate;
  }
  vs_[v].cost = kNever;
  if (r == Retri::Topology || r == Retri::Blocked) return Verdict::Topology;
  // The level whose aspect ratio admits the best split fill there is.
  if (min_ratio_ > 0 && retri_.run(m_, fan_, 0.0) == Retri::Ok && retri_.worst_ratio() > 0)
    vs_[v].cost = float(std::max(level, angle_ref_ * min_ratio_ / retri_.worst_ratio()) * (1.0 + 1e-6));
  return Verdict::NoSplit;
}

// Target mode: each fan from one loop vertex fills the polygon (the fill a
// half-edge collapse onto that vertex makes); the fan with the smallest
// attached error wins. The split planes (3.5) choose by shape, which on a
// curved surface can cut across it where a fan follows it: on a cortex at
// 8.5:1 fans cut the mean distance by 12%. A fan is refused on the same
// grounds as a split: a new edge that already exists (or joins two seam
// vertices) or a triangle facing against the average plane (for a crease,
// its side's plane). `d` is the distance criterion's value; returns the
// winner's error, or infinity with no fan, with retri_ (and best_tris_) and
// attached_ holding the winner's fill.
double Decimator::best_fill(double d) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  winner_ = -1;
  winner_turn_ = 1.0;
  auto& out = retri_.mutable_triangles();
  out.clear();
  const std::size_t k = fan_.loop.size();
  if (k < 4) return kInf;  // a triangle has one fill: the split planes'
  best_tris_.clear();
  double best = kInf;
  const bool crease = fan_.cls == VertexClass::InteriorEdge;
  for (std::size_t j = 0; j < k; ++j) {
    // A fan costs at least d: once the best is there, no fan can win.
    if (!(d < best)) break;
    // note: on a crease only a fan from one end of the feature edges keeps
    // the crease as an edge (the line between its two ends).
    if (crease && int(j) != fan_.feature[0] && int(j) != fan_.feature[1]) continue;
    double w = 1.0;
    if (!fan_fill(j, fan_tris_, w)) continue;
    if (!(d * w < best)) continue;
    out.assign(fan_tris_.begin(), fan_tris_.end());
    const double fe = w * std::max(d, std::sqrt(attached_error2()));
    // note: the mesh is read for existing edges only for a fan that would
    // win; those reads were a quarter of the engine's time.
    if (fe < best && fan_edges_free(j)) {
      winner_ = int(j);
      winner_turn_ = w;
      best = fe;
      best_tris_.swap(fan_tris_);
      keep_assignment();
    }
  }
  out.assign(best_tris_.begin(), best_tris_.end());
  if (best < kInf) restore_assignment();
  return best;
}

void Decimator::keep_assignment() {
  best_nearest_.resize(attached_.size());
  for (std::size_t i = 0; i < attached_.size(); ++i) best_nearest_[i] = attached_[i].tri;
}

void Decimator::restore_assignment() {
  for (std::size_t i = 0; i < attached_.size(); ++i) attached_[i].tri = best_nearest_[i];
}

// The fan from loop position j: false if a triangle of it would face
// against the average plane. `turn` is its cost factor: how far its
// triangles turn from the ones they replace on the same loop edges, past
// fan_turn_degrees_, in proportion (twice the angle, twice the cost); 1
// without the normal criterion.
bool Decimator::fan_fill(std::size_t j, std::vector<VertexIndex>& out, double& turn) const {
  const std::size_t k = fan_.loop.size();
  out.clear();
  double worst = 1.0;
  int flat = 0;
  for (std::size_t i = 1; i + 1 < k; ++i) {
    const std::size_t b = (j + i) % k, c = (j + i + 1) % k;
    const Vec3 cr = cross(fan_.pts[b] - fan_.pts[j], fan_.pts[c] - fan_.pts[j]);
    if (!(dot(cr, fan_.normal) > 0) && !on_zero_hole_edge(fan_.pts[j], fan_.pts[b], fan_.pts[c], i == 1, i + 2 == k))
      return false;
    if (m_.grid && MeshState::flat(loop_q_[j], loop_q_[b], loop_q_[c]) && ++flat > flat_allowance(m_, fan_))
      return false;
    // The fan triangle on loop edge (b, c) is the one this triangle replaces
    // there; a boundary's closing edge replaces none.
    const double l = b < fan_.tris.size() ? length(cr) * fan_.tri_len[b] : 0.0;
    if (l > 0) worst = std::min(worst, dot(cr, fan_.tri_cross[b]) / l);
    out.insert(out.end(), {fan_.loop[j], fan_.loop[b], fan_.loop[c]});
  }
  turn = 1.0;
  // note: a fan that turns less than the limit costs 1 whatever its angle;
  // the cosine's margin keeps that test on the safe side of acos's rounding.
  if (fan_turn_degrees_ > 0 && !(worst > cos_fan_turn_))
    turn = std::max(1.0, std::acos(std::clamp(worst, -1.0, 1.0)) * 180.0 / kPi / fan_turn_degrees_);
  return true;
}

// No new edge of the fan from loop position j exists already or joins two seam vertices.
bool Decimator::fan_edges_free(std::size_t j) const {
  const std::size_t k = fan_.loop.size();
  // note: a boundary fan's triangles close the hole's edge too; if another
  // removal has made that edge since the fan was measured (a hint outlives
  // such an edit: it changes the loop vertices' fans, not this one), the fan
  // would collapse a hole (3.6).
  if (!fan_.closed && Retriangulator::blocked(m_, fan_)) return false;
  for (std::size_t i = 2; i + 1 < k; ++i) {
    const VertexIndex b = fan_.loop[(j + i) % k];
    if (m_.edge_exists(fan_.loop[j], b) || m_.seam_edge(fan_.loop[j], b)) return false;
  }
  return true;
}

// A vertex whose fan is unchanged since an evaluation kept it is measured
// again on that evaluation's winning fill alone: the other fills lost on the
// same fan, and only the level has risen since. Returns the fill's error with
// retri_ and attached_ holding it, or infinity when the fill is no longer
// allowed (an edge it needs has appeared elsewhere) and the full evaluation
// must run.
double Decimator::hinted_fill(VertexIndex v, double d, double min_ratio) {
  const std::uint8_t h = vs_[v].hint;
  if (h == kSplitFill) {
    if (retri_.run(m_, fan_, min_ratio) != Retri::Ok) return std::numeric_limits<double>::infinity();
  } else {
    auto& out = retri_.mutable_triangles();
    double w = 1.0;
    if (h >= fan_.loop.size() || !fan_fill(h, out, w) || !fan_edges_free(h)) {
      out.clear();
      return std::numeric_limits<double>::infinity();
    }
    winner_ = int(h);
    return w * std::max(d, std::sqrt(attached_error2()));
  }
  winner_ = -1;
  return std::max(d, std::sqrt(attached_error2()));
}

// After apply() put new triangle i into slot fan_.tris[i]: each attached
// vertex joins the list of its nearest new triangle.
void Decimator::relink_points() {
  // note: the evaluation that chose this fill left each point's nearest
  // triangle in attached_ (best_fill restores the winner's).
  if (attached_for_ != fan_.centre) attached_error2();
  for (TriIndex t : fan_.tris) m_.head(t) = kNoPoint;
  for (const Attached& a : attached_) {
    const TriIndex slot = fan_.tris[a.tri];
    pt_next_[a.v] = m_.head(slot);
    m_.head(slot) = a.v;
  }
}

// A removal (or a swap) changed the vertex's fan: it gets a fresh key, so it
// is evaluated again when that key comes up. The key is a lower bound where
// one is cheap (a SIMPLE vertex's plane distance, the current level
// otherwise), raised to kStaleKeyShare of the cost a vertex was last kept at:
// that share is an estimate, not a bound, and a vertex whose cost fell comes
// up later than its cost would bring it.
void Decimator::rekey(VertexIndex u) {
  VertexState& s = vs_[u];
  if (s.flags & (kDead | kLocked)) return;
  const double kept = (s.verdict == Verdict::TooFar || s.verdict == Verdict::Held) && s.cost < kNever
                          ? kStaleKeyShare * double(s.cost)
                          : 0.0;
  s.cost = s.cls == VertexClass::Simple ? key_at_least(std::max({plane_distance(u), carried_in(u), kept}))
                                        : key_at_least(std::max(watermark_, kept));
  if (s.flags & kTwin) s.cost = 0;
  s.hint = kNoHint;
  heap_.update(u, s.cost);
}

// Target mode's step: the cheapest vertex is evaluated at the level it brings
// (never below the level reached so far, nor the next key: nothing cheaper
// is known), and either goes or returns to the heap with its new cost.
void Decimator::pop_and_evaluate(double cap) {
  const VertexIndex v = heap_.pop();
  prefetch_next(0);
  float& key = vs_[v].cost;
  double level = std::max(double(key), watermark_);
  if (!heap_.empty()) level = std::max(level, double(heap_.top_key()));
  level = std::min(level, cap);
  watermark_ = std::max(watermark_, std::min(double(key), cap));
  const Verdict r = evaluate(v, level);
  prefetch_next(pf_stage_ < 2 ? 2 : 3);
  record(v, r);
  if (r == Verdict::Removed || !(key < kNever)) return;
  // note: the new key must lie above the level just tried, or the vertex
  // would come straight back with the same verdict.
  if (!(double(key) > level)) {
    float above = float(level);
    while (!(double(above) > level)) above = std::nextafter(above, kNever);
    key = above;
  }
  heap_.update(v, key);
}

// The vertex that comes up next is most likely the heap's top, and its
// evaluation starts with a chain of dependent reads (where its ring lies, the
// ring, its triangles, their corners' positions), each a cache miss on a big
// mesh. Each stage asks for one link, the next stage later in this
// evaluation reads it. On the 2.1M scalp at 8.5:1 the engine takes 0.85 of
// the time it took without them (classify's reads alone had been a fifth of
// it); the same bytes come out, as the hints change no decision.
void Decimator::prefetch_next(int stage) {
  pf_stage_ = stage;
  if (heap_.empty()) return;
  const VertexIndex u = heap_.top();
  switch (stage) {
    case 0:
      m_.rings.prefetch_index(u);
      __builtin_prefetch(&vs_[u]);
      __builtin_prefetch(&plane_[u]);
      __builtin_prefetch(m_.positions + 3 * std::size_t(u));
      break;
    case 1: m_.rings.prefetch_ring(u); break;
    case 2:
      for (TriIndex t : m_.rings.ring(u)) __builtin_prefetch(m_.corners(t));
      break;
    default:
      for (TriIndex t : m_.rings.ring(u)) {
        const VertexIndex* c = m_.corners(t);
        for (int j = 0; j < 3; ++j) {
          __builtin_prefetch(m_.positions + 3 * std::size_t(c[j]));
          __builtin_prefetch(m_.neighbour_bits.data() + c[j]);
          m_.rings.prefetch_index(c[j]);
        }
        if (!pt_next_.empty() && c[3] != kNoPoint) {
          __builtin_prefetch(pt_next_.data() + c[3]);
          __builtin_prefetch(m_.positions + 3 * std::size_t(c[3]));
        }
      }
  }
}

// What a removal reads of its loop vertices: their edge filters (the fills'
// edge tests), state, planes and heap slots, then their rings.
void Decimator::prefetch_loop(int stage) const {
  for (VertexIndex u : fan_.loop) {
    if (stage == 0) {
      __builtin_prefetch(m_.neighbour_bits.data() + u);
      m_.rings.prefetch_index(u);
      __builtin_prefetch(&vs_[u]);
      __builtin_prefetch(&plane_[u]);
      heap_.prefetch(u);
    } else {
      m_.rings.prefetch_ring(u);
    }
  }
}

// The loop position of each new triangle's corners, and the fan's triangles
// prepared for distance queries.
void Decimator::prepare_fan_measure() {
  const auto& nt = retri_.triangles();
  const std::size_t k = fan_.loop.size(), n = fan_.tris.size();
  const Vec3 p = m_.pos(fan_.centre);
  corner_slot_.resize(nt.size());
  for (std::size_t c = 0; c < nt.size(); ++c) {
    std::size_t i = 0;
    while (i < k && fan_.loop[i] != nt[c]) ++i;
    corner_slot_[c] = std::uint32_t(i);
  }
  fan_prep_.resize(n);
  for (std::size_t i = 0; i < n; ++i) fan_prep_[i] = PreparedTriangle(p, fan_.pts[i], fan_.pts[i + 1 == k ? 0 : i + 1]);
}

// Is the edge between loop positions ia and ib of a new triangle a new edge
// (a split line, or a boundary's closing edge), and this its one direction?
bool Decimator::new_edge_once(std::size_t ia, std::size_t ib) const {
  const std::size_t k = fan_.loop.size();
  const std::size_t lo = std::min(ia, ib), hi = std::max(ia, ib);
  const bool closing = !fan_.closed && lo == 0 && hi == k - 1;
  const bool old_edge = hi == lo + 1 || (fan_.closed && lo == 0 && hi == k - 1);
  // Each split line appears once in each direction: take it once.
  return !old_edge && (ia < ib || closing);
}

// The largest squared distance from the midpoint of a new edge to the fan the
// new triangles replace; once it passes budget^2 the exact value no longer
// matters and the search stops.
double Decimator::new_edge_distance2(double budget) {
  const auto& nt = retri_.triangles();
  const std::size_t n = fan_.tris.size();
  const double budget2 = budget * budget;
  prepare_fan_measure();
  double worst = 0;
  for (std::size_t t = 0; t < nt.size(); t += 3)
    for (std::size_t j = 0; j < 3; ++j) {
      const std::size_t ia = corner_slot_[t + j], ib = corner_slot_[t + (j + 1) % 3];
      if (!new_edge_once(ia, ib)) continue;
      const Vec3 mid = (fan_.pts[ia] + fan_.pts[ib]) * 0.5;
      // The fan triangles at the line's ends are the likeliest nearest; a
      // midpoint already within `worst` cannot raise it, so its search stops.
      const std::size_t first = ia < n ? ia : n - 1;
      double best = fan_prep_[first].distance2(mid);
      for (std::size_t i = 0; i < n && best > worst; ++i)
        if (i != first && fan_prep_[i].plane2(mid) < best) best = std::min(best, fan_prep_[i].distance2(mid));
      worst = std::max(worst, best);
      if (worst > budget2) return worst;
    }
  return worst;
}

// Target mode: the new triangles sampled at their centroids and at the
// midpoints of their new edges (the split lines, and a boundary's closing
// edge), and the samples' squared distances to the fan the triangles replace,
// summed; a centroid counts twice, for the triangle's inside.
// note: against the attached points alone, these samples cut the mean
// distance by 5-30% at 3.5:1 and 0.5-8% at 8.5:1 on four MRI surfaces, and
// the normal deviation by 0.5-1.5 degrees at both. The points miss the new
// triangles that cut across the old surface's folds and voxel steps: they
// lie off the old surface between the vertices, where no point was. A
// centroid's weight of 1 gave 1-5% more mean distance on two of them, 0.5
// more still, weights in proportion to the triangles' areas 2% more on the
// scalp; choosing each fill by the samples too was 30-60% slower and no
// better, and the samples in the edge swaps' sums cost 1-1.6% at 8.5:1.
double Decimator::new_surface_error2() {
  const auto& nt = retri_.triangles();
  const std::size_t n = fan_.tris.size();
  if (n == 0) return 0.0;
  prepare_fan_measure();
  samples_.clear();
  for (std::size_t t = 0; t < nt.size(); t += 3) {
    const std::size_t s0 = corner_slot_[t], s1 = corner_slot_[t + 1], s2 = corner_slot_[t + 2];
    samples_.push_back({(fan_.pts[s0] + fan_.pts[s1] + fan_.pts[s2]) * (1.0 / 3.0), kCentroidWeight});
    for (std::size_t j = 0; j < 3; ++j) {
      const std::size_t ia = corner_slot_[t + j], ib = corner_slot_[t + (j + 1) % 3];
      if (new_edge_once(ia, ib)) samples_.push_back({(fan_.pts[ia] + fan_.pts[ib]) * 0.5, 1.0});
    }
  }
  const std::size_t count = samples_.size();
  const std::size_t m = fill_columns(sample_xyz_, count, [&](std::size_t j) { return samples_[j].at; });
  const double* xs = sample_xyz_.data();
  best2_.resize(m);
  nearest_.resize(m);
  std::fill(best2_.begin(), best2_.end(), std::numeric_limits<double>::infinity());
  for (std::size_t i = 0; i < n; ++i) fan_prep_[i].closer(i, xs, xs + m, xs + 2 * m, m, best2_.data(), nearest_.data());
  double sum = 0;
  for (std::size_t j = 0; j < count; ++j) sum += samples_[j].weight * best2_[j];
  return sum;
}

void Decimator::apply(VertexIndex v, float cost) {
  stats_.max_accumulated_error = std::max(stats_.max_accumulated_error, double(cost));
  ++removed_in_sweep_;
  const auto& nt = retri_.triangles();
  const std::size_t new_count = nt.size() / 3;
  // Unlink the fan from its loop vertices; the fan's slots take the new triangles.
  for (std::size_t k = 0; k < fan_.tris.size(); ++k) {
    const VertexIndex* c = m_.corners(fan_.tris[k]);
    add_plane(c, -1.0);
    for (int j = 0; j < 3; ++j)
      if (c[j] != v) m_.rings.remove(c[j], fan_.tris[k]);
  }
  for (std::size_t k = 0; k < fan_.tris.size(); ++k) {
    const TriIndex slot = fan_.tris[k];
    VertexIndex* c = m_.corners(slot);
    if (k < new_count) {
      for (int j = 0; j < 3; ++j) {
        c[j] = nt[3 * k + std::size_t(j)];
        m_.rings.add(c[j], slot);
      }
      add_plane(c, 1.0);
      if (!flip_mark_.empty()) flip_mark_[slot] = 1;
    } else {
      c[0] = c[1] = c[2] = kDeadTriangle;
    }
  }
  m_.live_triangles -= fan_.tris.size() - new_count;
  m_.rings.release(v);
  vs_[v].flags = kDead;

  for (VertexIndex u : fan_.loop) {
    m_.refresh_neighbour_bits(u);
    if (keeps_normals()) refresh_normal(u);
    if (p_.accumulate_error || target_mode_) vs_[u].error = std::max(vs_[u].error, cost);
  }
  if (target_mode_) {
    relink_points();
    for (VertexIndex u : fan_.loop) rekey(u);
    return;
  }
  // Loop vertices changed rings: they need a fresh verdict. Their neighbours
  // only see changed normals, which matter solely to a vertex the normal test
  // held back; any other verdict (distance, triangulation, class) depends on
  // the vertex's own fan alone, and a later evaluation redoes the normal test.
  for (VertexIndex u : fan_.loop) vs_[u].flags |= kDirty;
  if (!p_.normal_criterion) return;
  for (VertexIndex u : fan_.loop)
    for (TriIndex t : m_.rings.ring(u)) {
      const VertexIndex* c = m_.corners(t);
      for (int j = 0; j < 3; ++j)
        if (vs_[c[j]].verdict == Verdict::Normal) vs_[c[j]].flags |= kDirty;
    }
}

void Decimator::sweep(double level, std::uint64_t target, const ProgressFn& progress, const CancelToken* cancel,
                      double progress_base, double progress_span) {
  removed_in_sweep_ = 0;
  const std::size_t nv = vs_.size();
  const float flevel = float(level);
  for (std::size_t v = 0; v < nv; ++v) {
    if ((v & 0x3FFF) == 0) {
      if (cancel && cancel->cancelled()) return;
      if (progress) progress("decimate", progress_base + progress_span * double(v) / double(nv));
    }
    const std::uint8_t f = vs_[v].flags;
    if (f & (kDead | kLocked)) continue;
    if (!(f & (kDirty | kTwin)) && vs_[v].cost > flevel) continue;
    vs_[v].flags = std::uint8_t(f & ~kDirty);
    if (vs_[v].cls == VertexClass::Simple && !(f & kTwin) && plane_too_far(VertexIndex(v), level)) {
      record(VertexIndex(v), Verdict::TooFar);
      continue;
    }
    record(VertexIndex(v), evaluate(VertexIndex(v), level));
    if (target && m_.live_triangles <= target) return;
  }
}

// The smallest threshold at which some vertex could go: 0 if a vertex awaits
// a fresh verdict, infinity if every vertex is kept for good.
double Decimator::next_candidate_cost() const {
  if (target_mode_) return heap_.empty() ? double(kNever) : double(heap_.top_key());
  float best = kNever;
  for (std::size_t v = 0; v < vs_.size(); ++v) {
    const std::uint8_t f = vs_[v].flags;
    if (f & (kDead | kLocked)) continue;
    if (f & kDirty) return 0.0;
    best = std::min(best, vs_[v].cost);
  }
  return double(best);
}

void Decimator::count_kept() {
  Stats::Kept& k = stats_.kept;
  for (std::size_t v = 0; v < vs_.size(); ++v) {
    if (vs_[v].flags & kDead) continue;
    if (vs_[v].flags & kLocked) {
      ++k.locked;
      continue;
    }
    switch (vs_[v].verdict) {
      case Verdict::Never:
      case Verdict::Held: ++k.classification; break;
      case Verdict::Normal: ++k.normal; break;
      case Verdict::NoSplit: ++k.triangulation; break;
      case Verdict::Topology: ++k.topology; break;
      default: ++k.distance; break;
    }
  }
}

Output Decimator::compact() {
  Output out;
  const std::size_t nv = vs_.size();
  out.vertex_map.assign(nv, kInvalidVertex);
  VertexIndex next = 0;
  for (std::size_t v = 0; v < nv; ++v)
    if (!(vs_[v].flags & kDead)) out.vertex_map[v] = next++;
  out.positions.resize(3 * std::size_t(next));
  for (std::size_t v = 0; v < nv; ++v)
    if (out.vertex_map[v] != kInvalidVertex)
      for (int k = 0; k < 3; ++k) out.positions[3 * std::size_t(out.vertex_map[v]) + k] = in_.positions[3 * v + k];
  out.error.resize(nv);
  for (std::size_t v = 0; v < nv; ++v) out.error[v] = vs_[v].error;
  out.triangles.reserve(3 * m_.live_triangles);
  const bool attach = target_mode_ && in_.report_attached;
  if (attach) out.attached_to.assign(nv, kInvalidVertex);
  for (TriIndex t = 0; t < m_.slots(); ++t) {
    const VertexIndex* c = m_.corners(t);
    if (c[0] == kDeadTriangle) continue;
    if (attach)
      for (std::uint32_t q = m_.head(t); q != kNoPoint; q = pt_next_[q])
        out.attached_to[q] = std::uint32_t(out.triangles.size() / 3);
    for (int k = 0; k < 3; ++k) out.triangles.push_back(out.vertex_map[c[k]]);
  }
  return out;
}

// Target mode, after each level and at the end: an edge whose two triangles
// would lie nearer the points attached to them with the other diagonal is
// swapped (the edge swap of Hoppe, DeRose, Duchamp, McDonald & Stuetzle,
// "Mesh optimization", 1993, without moving a vertex). Each removal chose its
// fill against the points it saw then; later removals around it change which
// diagonal fits best.
// note: a swap is taken only when the attached points' sum of squared
// distances falls, so the total falls with every swap and the pass ends.
bool Decimator::try_flip(TriIndex t, int j, bool before_target) {
  const VertexIndex* ct = m_.corners(t);
  const VertexIndex a = ct[j], b = ct[(j + 1) % 3], c = ct[(j + 2) % 3];
  TriIndex u = 0;
  int found = 0;
  for (TriIndex s : m_.rings.ring(a))
    if (s != t && MeshState::has(m_.corners(s), b)) {
      u = s;
      ++found;
    }
  if (found != 1) return false;
  const VertexIndex* cu = m_.corners(u);
  int ia = 0;
  while (cu[ia] != a) ++ia;
  // u must run b -> a -> d, the edge's other side with the same orientation.
  if (cu[(ia + 2) % 3] != b) return false;
  const VertexIndex d = cu[(ia + 1) % 3];
  if (d == c || m_.edge_exists(c, d) || m_.seam_edge(c, d)) return false;
  if (!m_.rings.can_add(c, 1) || !m_.rings.can_add(d, 1)) return false;
  if (m_.head(t) == kNoPoint && m_.head(u) == kNoPoint) return false;

  const Vec3 A = m_.pos(a), B = m_.pos(b), C = m_.pos(c), D = m_.pos(d);
  const Vec3 nt = cross(B - A, C - A), nu = cross(A - B, D - B);
  const Vec3 n1 = cross(D - A, C - A), n2 = cross(B - D, C - D);  // (a, d, c) and (d, b, c)
  if (!(dot(n1, nt) > 0 && dot(n1, nu) > 0 && dot(n2, nt) > 0 && dot(n2, nu) > 0 && dot(n1, n2) > 0)) return false;
  if (flip_crease_degrees_ < 180.0) {
    auto angle = [](Vec3 x, Vec3 y) {
      const double l = length(x) * length(y);
      return l > 0 ? std::acos(std::clamp(dot(x, y) / l, -1.0, 1.0)) * 180.0 / kPi : 0.0;
    };
    if (angle(n1, n2) > std::max(angle(nt, nu), flip_crease_degrees_)) return false;
  }
  if (m_.grid) {
    const int before = int(m_.flat_on_grid(a, b, c)) + int(m_.flat_on_grid(b, a, d));
    const int after = int(m_.flat_on_grid(a, d, c)) + int(m_.flat_on_grid(d, b, c));
    if (after > 0 && after >= before) return false;
  }

  // The points of t, then u's, in columns (PreparedTriangle::closer): each
  // to its own triangle now, and to the nearer of the two new ones.
  flip_pts_.clear();
  std::size_t on_t = 0;
  for (const TriIndex s : {t, u}) {
    for (std::uint32_t q = m_.head(s); q != kNoPoint; q = pt_next_[q]) flip_pts_.push_back(q);
    if (s == t) on_t = flip_pts_.size();
  }
  const std::size_t count = flip_pts_.size();
  const std::size_t m = fill_columns(flip_xyz_, count, [&](std::size_t j) { return m_.pos(flip_pts_[j]); });
  const double* xs = flip_xyz_.data();
  flip_old_.resize(m);
  flip_new_.resize(m);
  flip_near_.resize(m);
  constexpr double kInf = std::numeric_limits<double>::infinity();
  std::fill(flip_old_.begin(), flip_old_.end(), kInf);
  std::fill(flip_new_.begin(), flip_new_.end(), kInf);
  // note: closer's nearest is a scratch here for the old triangles; for the
  // new ones it says which of the two takes each point (a tie: t's (a, d, c)).
  PreparedTriangle(A, B, C).closer(0, xs, xs + m, xs + 2 * m, on_t, flip_old_.data(), flip_near_.data());
  PreparedTriangle(B, A, D).closer(1, xs + on_t, xs + m + on_t, xs + 2 * m + on_t, count - on_t,
                                   flip_old_.data() + on_t, flip_near_.data() + on_t);
  PreparedTriangle(A, D, C).closer(0, xs, xs + m, xs + 2 * m, m, flip_new_.data(), flip_near_.data());
  PreparedTriangle(D, B, C).closer(1, xs, xs + m, xs + 2 * m, m, flip_new_.data(), flip_near_.data());
  double old_sum = 0, new_sum = 0, new_max = 0;
  for (std::size_t i = 0; i < count; ++i) {
    old_sum += flip_old_[i];
    new_sum += flip_new_[i];
    new_max = std::max(new_max, flip_new_[i]);
  }
  // note: points on a flat quad lie at rounding-noise distances that depend
  // on the corners' order; without a floor such a pair swaps back and forth.
  const double floor2 = 1e-12 * std::max(length2(A - B), length2(C - D)) * double(flip_pts_.size());
  if (!(new_sum < old_sum * (1.0 - 1e-6) - floor2)) return false;
  // The largest removal cost bounds every attached point's distance (Stats); a swap keeps that true.
  const double bound = stats_.max_accumulated_error;
  if (new_max > bound * bound) return false;
  // note: the points miss a bent quad's other sheet: where the pair has few
  // points, a swap could move the surface between them past the bound. Each
  // diagonal's midpoint must lie within it of the other pair. Without this
  // the demo's skin (a smoothed surface) lost 0.18 mm of Hausdorff distance
  // (0.253 -> 0.429) and 0.13 degrees of normal; the MRI staircases pay up
  // to 1% of mean distance for it.
  const Vec3 old_mid = (A + B) * 0.5, new_mid = (C + D) * 0.5;
  if (std::min(distance2_to_triangle(old_mid, A, D, C), distance2_to_triangle(old_mid, D, B, C)) > bound * bound ||
      std::min(distance2_to_triangle(new_mid, A, B, C), distance2_to_triangle(new_mid, B, A, D)) > bound * bound)
    return false;

  add_plane(ct, -1.0);
  add_plane(cu, -1.0);
  m_.rings.remove(a, u);
  m_.rings.remove(b, t);
  m_.rings.add(c, u);
  m_.rings.add(d, t);
  VertexIndex* wt = m_.corners(t);
  VertexIndex* wu = m_.corners(u);
  wt[0] = a;
  wt[1] = d;
  wt[2] = c;
  wu[0] = d;
  wu[1] = b;
  wu[2] = c;
  add_plane(wt, 1.0);
  add_plane(wu, 1.0);
  for (VertexIndex w : {a, b, c, d}) m_.refresh_neighbour_bits(w);
  m_.head(t) = m_.head(u) = kNoPoint;
  for (std::size_t i = 0; i < count; ++i) {
    const std::uint32_t q = flip_pts_[i];
    const TriIndex s = flip_near_[i] == 0 ? t : u;
    pt_next_[q] = m_.head(s);
    m_.head(s) = q;
  }
  const float e = float(std::sqrt(new_max));
  for (VertexIndex w : {a, b, c, d}) vs_[w].error = std::max(vs_[w].error, e);
  ++stats_.flips;
  // Before the target: the four corners' fans changed, so they are keyed
  // afresh as a removal's loop is.
  if (before_target)
    for (VertexIndex w : {a, b, c, d}) rekey(w);
  return true;
}

void Decimator::flip_all(bool before_target) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t slots = m_.slots();
  auto& queue = flip_queue_;
  queue.clear();
  for (std::size_t t = 0; t < slots; ++t)
    if (flip_mark_[t]) {
      if (m_.corners(TriIndex(t))[0] != kDeadTriangle && m_.head(TriIndex(t)) != kNoPoint)
        queue.push_back(TriIndex(t));
      else
        flip_mark_[t] = 0;
    }
  // note: every swap lowers the attached points' total, so the pass ends;
  // the cap only bounds a pass that would crawl through tiny gains.
  const std::size_t max_visits = 16 * queue.size();
  std::size_t head = 0;
  for (std::size_t visits = 0; head < queue.size() && visits < max_visits; ++visits) {
    const TriIndex t = queue[head++];
    flip_mark_[t] = 0;
    if (head > (std::size_t(1) << 16) && head * 2 > queue.size()) {
      queue.erase(queue.begin(), queue.begin() + std::ptrdiff_t(head));
      head = 0;
    }
    for (int j = 0; j < 3; ++j) {
      if (!try_flip(t, j, before_target)) continue;
      // Both slots changed; between them they hold the quad's four outer edges.
      const VertexIndex* c = m_.corners(t);
      for (TriIndex s : m_.rings.ring(c[2]))
        if (!flip_mark_[s] && MeshState::has(m_.corners(s), c[1])) {
          flip_mark_[s] = 1;
          queue.push_back(s);
        }
      break;
    }
  }
  stats_.seconds_flip += seconds_since(t0);
}

void Decimator::start(double initial_level) {
  using clock = std::chrono::steady_clock;
  auto t0 = clock::now();
  target_mode_ = p_.target_triangles > 0;
  angle_ref_ = p_.distance_to_plane > 0 ? p_.distance_to_plane : std::max(initial_level, 1e-12);
  build();
  stats_.seconds_build = seconds_since(t0);
  t0 = clock::now();
  classify_all(target_mode_ ? initial_level : 0.0);
  stats_.seconds_classify = seconds_since(t0);
  input_tris_ = m_.live_triangles;
  note_peak();
}

void Decimator::note_peak() {
  // note: the vertex normals are counted as held, not per vertex: target mode keeps none.
  peak_bytes_ =
      std::max(peak_bytes_, m_.tris.capacity() * 4 + m_.rings.bytes() + heap_.bytes() +
                                m_.neighbour_bits.capacity() * sizeof(m_.neighbour_bits[0]) + pt_next_.capacity() * 4 +
                                normal_.capacity() * 4 + flip_mark_.capacity() + flip_queue_.capacity() * 4 +
                                vs_.size() * (sizeof(VertexState) + sizeof(PlaneSums)));
}

std::uint64_t Decimator::run_level(double level, std::uint64_t stop_at, const ProgressFn& progress,
                                   const CancelToken* cancel, const Stepper::LiveFn& live) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::uint64_t before = m_.live_triangles;
  const std::uint64_t target = std::max<std::uint64_t>(stop_at, 1);
  const double done =
      input_tris_ > target ? double(input_tris_ - m_.live_triangles) / double(input_tris_ - target) : 1.0;
  if (target_mode_) {
    removed_in_sweep_ = 0;
    std::uint64_t steps = 0;
    while (m_.live_triangles > stop_at && !heap_.empty() && double(heap_.top_key()) <= level) {
      if ((++steps & 0xFFF) == 0) {
        if (cancel && cancel->cancelled()) break;
        if (progress)
          progress("decimate",
                   input_tris_ > target ? double(input_tris_ - m_.live_triangles) / double(input_tris_ - target) : 1.0);
        if (live) live(m_.live_triangles);
      }
      pop_and_evaluate(level);
    }
    // note: swapping after every level, not only at the end, lets the next
    // level's removals start from the better diagonals: on two cortices and
    // the scalp at 8.5:1, 0.6-1.6% less mean distance, 0.04-0.17 degrees less
    // normal deviation.
    const double flip_before = stats_.seconds_flip;
    if (p_.flip_edges && m_.live_triangles > stop_at && !(cancel && cancel->cancelled())) flip_all(true);
    stats_.sweeps.push_back({level, removed_in_sweep_, m_.live_triangles});
    stats_.final_threshold = std::max(stats_.final_threshold, watermark_);
    stats_.seconds_decimate += seconds_since(t0) - (stats_.seconds_flip - flip_before);
    return before - m_.live_triangles;
  }
  for (int s = 0; s < std::max(1, p_.sweeps_per_level); ++s) {
    if (m_.live_triangles <= stop_at) break;
    sweep(level, stop_at, progress, cancel, done, 0.0);
    stats_.sweeps.push_back({level, removed_in_sweep_, m_.live_triangles});
    if (removed_in_sweep_ == 0 || m_.live_triangles <= stop_at || (cancel && cancel->cancelled())) break;
  }
  stats_.final_threshold = std::max(stats_.final_threshold, level);
  stats_.seconds_decimate += seconds_since(t0);
  return before - m_.live_triangles;
}

Output Decimator::finish() {
  note_peak();
  count_kept();
  if (target_mode_ && p_.flip_edges) flip_all(false);
  const auto t0 = std::chrono::steady_clock::now();
  Output out = compact();
  stats_.seconds_compact = seconds_since(t0);
  stats_.peak_engine_bytes = peak_bytes_ + out.positions.capacity() * 4 + out.triangles.capacity() * 4 +
                             out.vertex_map.capacity() * 4 + out.attached_to.capacity() * 4;
  out.stats = stats_;
  return out;
}

Output Decimator::run(const ProgressFn& progress, const CancelToken* cancel) {
  const Schedule sch = target_schedule(p_, in_.reference_diagonal > 0 || p_.target_triangles == 0
                                               ? in_.reference_diagonal
                                               : compute_bounds(in_.positions).diagonal());
  start(sch.initial);
  if (!target_mode_) {
    const auto t0 = std::chrono::steady_clock::now();
    const int iterations = std::max(1, p_.iterations);
    for (int it = 0; it < iterations; ++it) {
      sweep(0.0, 0, progress, cancel, double(it) / iterations, 1.0 / iterations);
      stats_.sweeps.push_back({p_.distance_to_plane, removed_in_sweep_, m_.live_triangles});
      if (removed_in_sweep_ == 0 || (cancel && cancel->cancelled())) break;
    }
    stats_.final_threshold = p_.distance_to_plane;
    stats_.seconds_decimate = seconds_since(t0);
  } else {
    const std::uint64_t target = p_.target_triangles;
    double level = sch.initial;
    while (m_.live_triangles > target) {
      run_level(level, target, progress, cancel);
      if (m_.live_triangles <= target || (cancel && cancel->cancelled()) || level >= sch.max) break;
      // note: a level below every cached cost removes nothing, so skip straight
      // to the cheapest one; with no candidate left at all, the mesh is stuck.
      const double next = next_candidate_cost();
      if (!(next < std::numeric_limits<double>::infinity())) break;
      level = std::min(std::max(level + sch.step, next), sch.max);
    }
    stats_.target_met = m_.live_triangles <= target;
  }
  return finish();
}

}  // namespace

const char* vertex_class_name(VertexClass c) {
  switch (c) {
    case VertexClass::Simple: return "simple";
    case VertexClass::Complex: return "complex";
    case VertexClass::Boundary: return "boundary";
    case VertexClass::InteriorEdge: return "interior_edge";
    case VertexClass::Corner: return "corner";
  }
  return "?";
}

Schedule target_schedule(const Parameters& p, double diagonal) {
  Schedule s;
  s.initial = p.initial_error > 0 ? p.initial_error : 0.0005 * diagonal;
  s.step = p.error_increment > 0 ? p.error_increment : 0.0005 * diagonal;
  // note: a summed cost climbs past the largest distance as points pile up;
  // capped at 5% of the diagonal, small models stopped short of their target
  // (assimp's sphereWithHole at 5.2:1 of 8.5, Spider at 7.1:1), where a
  // level past the diagonal measures nothing any more.
  s.max = p.max_error > 0 ? p.max_error : diagonal;
  return s;
}

struct Stepper::Impl {
  Decimator d;
  Impl(const Input& in, const Parameters& p) : d(in, p) {}
};

Stepper::Stepper(const Input& input, const Parameters& params, double initial_level)
    : impl_(std::make_unique<Impl>(input, params)) {
  impl_->d.start(initial_level);
}
Stepper::~Stepper() = default;
Stepper::Stepper(Stepper&&) noexcept = default;
Stepper& Stepper::operator=(Stepper&&) noexcept = default;
std::uint64_t Stepper::live_triangles() const { return impl_->d.live_triangles(); }
std::uint64_t Stepper::run_level(double level, std::uint64_t stop_at, const CancelToken* cancel, const LiveFn& live) {
  return impl_->d.run_level(level, stop_at, {}, cancel, live);
}
double Stepper::next_level() const { return impl_->d.next_candidate_cost(); }
Output Stepper::finish() { return impl_->d.finish(); }

Output decimate(const Input& input, const Parameters& params, const ProgressFn& progress, const CancelToken* cancel) {
  Decimator d(input, params);
  return d.run(progress, cancel);
}

std::vector<VertexClass> classify_vertices(const Input& input, const Parameters& params) {
  MeshState m;
  m.positions = input.positions.data();
  m.load_triangles(input.triangles, 0);
  const std::size_t nv = input.positions.size() / 3;
  m.rings.build(input.triangles, nv);
  std::vector<VertexClass> out(nv, VertexClass::Complex);
  Fan fan;
  ClassifyScratch scratch;
  const double cos_feature = std::cos(params.feature_angle * kPi / 180.0);
  for (std::size_t v = 0; v < nv; ++v) out[v] = classify(m, VertexIndex(v), cos_feature, fan, scratch);
  return out;
}

void apply_output(Mesh& mesh, Output&& out) {
  std::size_t kept = 0;
  for (VertexIndex m : out.vertex_map)
    if (m != kInvalidVertex) ++kept;
  compact_vertices(mesh, out.vertex_map, kept);
  mesh.positions = std::move(out.positions);
  mesh.triangles = std::move(out.triangles);
}

}  // namespace pare::engine
