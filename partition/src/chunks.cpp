#include "chunks.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <limits>
#include <memory>
#include <mutex>

namespace pare::partition {
namespace {

std::uint32_t build_tree(ChunkTree& tree, std::span<const float> pos, std::vector<VertexIndex>& order,
                         std::size_t begin, std::size_t end, std::uint64_t max_vertices, bool shifted) {
  const auto id = std::uint32_t(tree.nodes.size());
  tree.nodes.emplace_back();
  const std::size_t count = end - begin;
  if (count <= max_vertices || count < 2) {
    tree.nodes[id].chunk = tree.chunk_count++;
    return id;
  }
  float lo[3], hi[3];
  for (int k = 0; k < 3; ++k) lo[k] = hi[k] = pos[3 * std::size_t(order[begin]) + std::size_t(k)];
  for (std::size_t i = begin; i < end; ++i)
    for (int k = 0; k < 3; ++k) {
      const float x = pos[3 * std::size_t(order[i]) + std::size_t(k)];
      lo[k] = std::min(lo[k], x);
      hi[k] = std::max(hi[k], x);
    }
  int axis = 0;
  for (int k = 1; k < 3; ++k)
    if (hi[k] - lo[k] > hi[axis] - lo[axis]) axis = k;
  // note: the shifted plan cuts every node at its tercile, not its median:
  // below the root, a median cut of a symmetric part tends to fall where
  // the first plan's did, a tercile cut does not.
  const std::size_t at = begin + (shifted ? count / 3 : count / 2);
  const auto a = std::size_t(axis);
  std::nth_element(order.begin() + std::ptrdiff_t(begin), order.begin() + std::ptrdiff_t(at),
                   order.begin() + std::ptrdiff_t(end), [&](VertexIndex u, VertexIndex v) {
                     const float cu = pos[3 * std::size_t(u) + a], cv = pos[3 * std::size_t(v) + a];
                     return cu < cv || (cu == cv && u < v);
                   });
  const float cut = pos[3 * std::size_t(order[at]) + a];
  const std::uint32_t left = build_tree(tree, pos, order, begin, at, max_vertices, shifted);
  const std::uint32_t right = build_tree(tree, pos, order, at, end, max_vertices, shifted);
  ChunkTree::Node& n = tree.nodes[id];
  n.axis = axis;
  n.cut = cut;
  n.left = left;
  n.right = right;
  return id;
}

}  // namespace

ChunkTree plan_tree(std::span<const float> positions, std::uint64_t max_vertices, bool shifted) {
  ChunkTree tree;
  tree.chunk_count = 0;
  const std::size_t nv = positions.size() / 3;
  if (max_vertices == 0 || nv <= max_vertices) {
    tree.nodes.emplace_back();
    tree.chunk_count = 1;
    return tree;
  }
  std::vector<VertexIndex> order(nv);
  for (std::size_t v = 0; v < nv; ++v) order[v] = VertexIndex(v);
  build_tree(tree, positions, order, 0, nv, max_vertices, shifted);
  return tree;
}

ChunkId chunk_of(const ChunkTree& tree, std::span<const float> positions, const VertexIndex* corners) {
  if (tree.chunk_count <= 1) return 0;
  float c[3];
  for (int k = 0; k < 3; ++k) {
    float s = 0;
    for (int j = 0; j < 3; ++j) s += positions[3 * std::size_t(corners[j]) + std::size_t(k)];
    c[k] = s / 3.0f;
  }
  return tree.locate(c);
}

ChunkPlan plan_chunks(const Mesh& mesh, std::uint64_t max_triangles, bool shifted) {
  const std::size_t nt = mesh.triangle_count();
  ChunkPlan plan;
  plan.triangle_chunk.assign(nt, 0);
  if (nt == 0) return plan;
  const std::uint64_t max_vertices = max_triangles == 0 ? 0 : std::max<std::uint64_t>(1, max_triangles / 2);
  const ChunkTree tree = plan_tree(mesh.positions, max_triangles == 0 || nt <= max_triangles ? 0 : max_vertices,
                                   shifted);
  plan.chunk_count = tree.chunk_count;
  for (std::size_t t = 0; t < nt; ++t) plan.triangle_chunk[t] = chunk_of(tree, mesh.positions, &mesh.triangles[3 * t]);
  return plan;
}

Partitioner::Partitioner(const ChunkTree& tree, std::span<const float> positions, TriangleStore& store)
    : tree_(tree), positions_(positions), store_(store) {
  constexpr ChunkId kNone = 0xFFFFFFFFu;
  owner_.assign(positions.size() / 3, kNone);
  shared_.assign(positions.size() / 3, 0);
  batch_.resize(tree.chunk_count);
}

Status Partitioner::add(std::span<const VertexIndex> tris) {
  constexpr ChunkId kNone = 0xFFFFFFFFu;
  for (std::size_t i = 0; i + 2 < tris.size(); i += 3) {
    const ChunkId c = chunk_of(tree_, positions_, &tris[i]);
    for (int j = 0; j < 3; ++j) {
      const VertexIndex v = tris[i + std::size_t(j)];
      if (owner_[v] == kNone) owner_[v] = c;
      else if (owner_[v] != c) shared_[v] = 1;
    }
    batch_[c].insert(batch_[c].end(), &tris[i], &tris[i] + 3);
  }
  triangles_ += tris.size() / 3;
  for (ChunkId c = 0; c < batch_.size(); ++c) {
    if (batch_[c].empty()) continue;
    if (Status s = store_.append(c, batch_[c]); !s) return s;
    batch_[c].clear();
  }
  return Status::ok();
}

std::vector<std::uint8_t> Partitioner::take_shared() {
  owner_ = {};
  batch_ = {};
  return std::move(shared_);
}

std::vector<std::uint8_t> shared_vertices(const Mesh& mesh, const ChunkPlan& plan) {
  const std::size_t nv = mesh.vertex_count();
  constexpr ChunkId kNone = 0xFFFFFFFFu;
  std::vector<ChunkId> owner(nv, kNone);
  std::vector<std::uint8_t> shared(nv, 0);
  for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
    const ChunkId c = plan.triangle_chunk[t];
    for (int j = 0; j < 3; ++j) {
      const VertexIndex v = mesh.triangles[3 * t + j];
      if (owner[v] == kNone) owner[v] = c;
      else if (owner[v] != c) shared[v] = 1;
    }
  }
  return shared;
}

namespace {

struct ChunkResult {
  std::vector<VertexIndex> kept;       // global ids of the vertices the chunk keeps
  std::vector<VertexIndex> triangles;  // global ids
  std::vector<std::pair<VertexIndex, float>> error;  // global id, error bound
  engine::Stats stats;
};

}  // namespace

void add_stats(engine::Stats& into, const engine::Stats& s) {
  for (std::size_t k = 0; k < into.initial_classes.size(); ++k) into.initial_classes[k] += s.initial_classes[k];
  into.rejected_normal += s.rejected_normal;
  into.rejected_distance += s.rejected_distance;
  into.rejected_triangulation += s.rejected_triangulation;
  into.rejected_topology += s.rejected_topology;
  into.kept.locked += s.kept.locked;
  into.kept.classification += s.kept.classification;
  into.kept.normal += s.kept.normal;
  into.kept.distance += s.kept.distance;
  into.kept.triangulation += s.kept.triangulation;
  into.kept.topology += s.kept.topology;
  into.seconds_build += s.seconds_build;
  into.seconds_classify += s.seconds_classify;
  into.seconds_decimate += s.seconds_decimate;
  into.seconds_compact += s.seconds_compact;
  into.target_met = into.target_met && s.target_met;
  into.final_threshold = std::max(into.final_threshold, s.final_threshold);
  into.max_accumulated_error = std::max(into.max_accumulated_error, s.max_accumulated_error);
  into.peak_engine_bytes = std::max(into.peak_engine_bytes, s.peak_engine_bytes);
}

ChunkPassStats decimate_chunks(Mesh& mesh, std::vector<float>& error, const ChunkPlan& plan,
                               const engine::Parameters& params, double diagonal, const ChunkPass& pass,
                               const ProgressFn& progress, const CancelToken* cancel,
                               std::vector<std::uint8_t>* locked_out) {
  const std::vector<std::uint8_t> locked = shared_vertices(mesh, plan);
  std::unique_ptr<TriangleStore> store = memory_store(plan.chunk_count);
  for (std::size_t t = 0; t < mesh.triangle_count(); ++t)
    (void)store->append(plan.triangle_chunk[t], std::span<const VertexIndex>(&mesh.triangles[3 * t], 3));
  mesh.triangles = {};
  // note: the memory store cannot fail.
  return decimate_stored(mesh, error, *store, locked, params, diagonal, pass, progress, cancel, locked_out).value();
}

Result<ChunkPassStats> decimate_stored(Mesh& mesh, std::vector<float>& error, TriangleStore& store,
                                       const std::vector<std::uint8_t>& locked, const engine::Parameters& params,
                                       double diagonal, const ChunkPass& pass, const ProgressFn& progress,
                                       const CancelToken* cancel, std::vector<std::uint8_t>* locked_out) {
  ChunkPassStats st;
  const std::size_t nc = store.chunk_count();
  st.chunks = std::uint32_t(nc);
  const std::size_t nv = mesh.vertex_count();
  std::uint64_t nt = 0;
  for (std::size_t c = 0; c < nc; ++c) nt += store.triangles(ChunkId(c));
  st.triangles_in = nt;
  if (error.size() != nv) error.assign(nv, 0.0f);
  for (std::uint8_t l : locked) st.locked_vertices += l;

  // One chunk's engine input, in chunk-local vertex ids (sorted global ids).
  struct ChunkInput {
    std::vector<VertexIndex> global;
    std::vector<float> pos, carried;
    std::vector<std::uint8_t> lock;
    std::vector<VertexIndex> tris;
    engine::Input input() const {
      engine::Input in;
      in.positions = pos;
      in.triangles = tris;
      in.locked = lock;
      in.carried_error = carried;
      return in;
    }
  };
  auto extract = [&](std::size_t c, ChunkInput& ci) -> Status {
    std::vector<VertexIndex> tris;
    if (Status s = store.load(ChunkId(c), tris); !s) return s;
    ci.global = tris;
    std::sort(ci.global.begin(), ci.global.end());
    ci.global.erase(std::unique(ci.global.begin(), ci.global.end()), ci.global.end());
    const std::size_t n = ci.global.size();
    ci.pos.resize(3 * n);
    ci.lock.resize(n);
    ci.carried.resize(n);
    for (std::size_t l = 0; l < n; ++l) {
      for (int k = 0; k < 3; ++k) ci.pos[3 * l + k] = mesh.positions[3 * std::size_t(ci.global[l]) + k];
      ci.lock[l] = locked[ci.global[l]];
      ci.carried[l] = error[ci.global[l]];
    }
    for (VertexIndex& g : tris)
      g = VertexIndex(std::lower_bound(ci.global.begin(), ci.global.end(), g) - ci.global.begin());
    ci.tris = std::move(tris);
    return Status::ok();
  };
  std::vector<ChunkResult> results(nc);
  auto collect = [&](std::size_t c, const ChunkInput& ci, engine::Output&& out) {
    ChunkResult& r = results[c];
    r.stats = std::move(out.stats);
    r.stats.sweeps.clear();
    for (std::size_t l = 0; l < ci.global.size(); ++l)
      if (out.vertex_map[l] != kInvalidVertex) {
        r.kept.push_back(ci.global[l]);
        r.error.push_back({ci.global[l], out.error[l]});
      }
    r.triangles.reserve(out.triangles.size());
    for (VertexIndex o : out.triangles) r.triangles.push_back(r.kept[o]);
  };

  const int threads = std::max(1, pass.threads);
  tbb::task_arena arena(threads);
  // Runs f(c) for every chunk in `which`, at most `threads` at once.
  auto for_chunks = [&](const std::vector<std::uint32_t>& which, auto&& f) {
    if (threads == 1) {
      for (std::uint32_t c : which) f(std::size_t(c));
      return;
    }
    arena.execute([&] {
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, which.size(), 1),
                        [&](const tbb::blocked_range<std::size_t>& r) {
                          for (std::size_t i = r.begin(); i < r.end(); ++i) f(std::size_t(which[i]));
                        });
    });
  };
  std::mutex mutex;  // guards `failure` and the progress callback
  Status failure = Status::ok();
  auto fail = [&](Status s) {
    std::lock_guard<std::mutex> lock(mutex);
    if (failure) failure = std::move(s);
  };
  auto failed = [&] {
    std::lock_guard<std::mutex> lock(mutex);
    return !failure;
  };
  auto report = [&](double f) {
    if (!progress) return;
    std::lock_guard<std::mutex> lock(mutex);
    progress("decimate", f);
  };
  std::atomic<std::uint64_t> chunks_done{0};
  std::atomic<std::uint64_t> triangles_now{nt};
  auto counts = [&] {
    if (!pass.on_counts) return;
    std::lock_guard<std::mutex> lock(mutex);
    pass.on_counts(chunks_done.load(), triangles_now.load());
  };

  if (pass.target_triangles == 0 || nt <= pass.target_triangles) {
    // Fixed thresholds (or nothing to remove): every chunk on its own.
    std::vector<std::uint32_t> all(nc);
    for (std::size_t c = 0; c < nc; ++c) all[c] = std::uint32_t(c);
    for_chunks(all, [&](std::size_t c) {
      if ((cancel && cancel->cancelled()) || failed()) return;
      ChunkInput ci;
      if (Status s = extract(c, ci); !s) return fail(std::move(s));
      store.drop(ChunkId(c));
      engine::Output out;
      if (pass.target_triangles > 0) {
        out.vertex_map.resize(ci.global.size());
        for (std::size_t l = 0; l < ci.global.size(); ++l) out.vertex_map[l] = VertexIndex(l);
        out.triangles = ci.tris;
        out.error = ci.carried;
      } else {
        engine::Input in = ci.input();
        in.reference_diagonal = diagonal;
        out = engine::decimate(in, params);
      }
      triangles_now -= ci.tris.size() / 3 - out.triangles.size() / 3;
      collect(c, ci, std::move(out));
      report(double(++chunks_done) / double(nc));
      counts();
    });
  } else {
    // Target mode: the chunks of a wave climb one threshold schedule
    // together, so no chunk reaches errors the others never see. At each
    // level the surplus still to remove is shared out by live triangles; a
    // chunk that fills its share while it still has candidates gets another
    // share at the same level, and the level rises only when every chunk has
    // run dry at it. A wave aims at its proportional share of the target.
    engine::Parameters p = params;
    p.target_triangles = pass.target_triangles;
    const engine::Schedule sch = engine::target_schedule(p, diagonal);
    std::uint64_t wave_in_before = 0, removed_before = 0;
    const std::uint64_t total_surplus = nt - pass.target_triangles;
    for (std::size_t w0 = 0; w0 < nc && !(cancel && cancel->cancelled()) && !failed();) {
      std::size_t w1 = w0;
      std::uint64_t wave_in = 0;
      while (w1 < nc && (w1 == w0 || pass.wave_triangles == 0 ||
                         wave_in + store.triangles(ChunkId(w1)) <= pass.wave_triangles))
        wave_in += store.triangles(ChunkId(w1++));
      // The target up to the end of this wave, in proportion to the input so far.
      const auto target_upto = std::uint64_t(double(pass.target_triangles) * double(wave_in_before + wave_in) /
                                             double(nt));
      const std::uint64_t target_before =
          std::uint64_t(double(pass.target_triangles) * double(wave_in_before) / double(nt));
      const std::uint64_t target = target_upto - target_before;
      std::vector<std::uint32_t> wave;
      for (std::size_t c = w0; c < w1; ++c) wave.push_back(std::uint32_t(c));
      const std::size_t wn = wave.size();
      std::vector<ChunkInput> inputs(wn);
      std::vector<std::unique_ptr<engine::Stepper>> steppers(wn);
      for_chunks(wave, [&](std::size_t c) {
        const std::size_t i = c - w0;
        if (Status s = extract(c, inputs[i]); !s) return fail(std::move(s));
        store.drop(ChunkId(c));
        engine::Input in = inputs[i].input();
        in.reference_diagonal = diagonal;
        steppers[i] = std::make_unique<engine::Stepper>(in, p, sch.initial);
      });
      if (failed()) break;
      auto live = [&] {
        std::uint64_t n = 0;
        for (const auto& s : steppers) n += s->live_triangles();
        return n;
      };
      std::vector<std::uint64_t> stop(wn, 0);
      std::vector<std::uint8_t> dry(wn, 0);
      double level = sch.initial;
      std::uint64_t now = live();
      while (now > target && !(cancel && cancel->cancelled())) {
        std::fill(dry.begin(), dry.end(), 0);
        for (;;) {
          std::vector<std::uint32_t> wet;
          std::uint64_t wet_live = 0;
          for (std::size_t i = 0; i < wn; ++i)
            if (!dry[i]) {
              wet.push_back(std::uint32_t(w0 + i));
              wet_live += steppers[i]->live_triangles();
            }
          if (wet.empty() || now <= target || wet_live == 0) break;
          const std::uint64_t surplus = now - target;
          std::uint64_t cum = 0, given = 0;
          for (std::uint32_t c : wet) {
            const std::uint64_t lc = steppers[c - w0]->live_triangles();
            cum += lc;
            // note: in double, exact enough and the same on every run.
            const auto upto = std::uint64_t(double(cum) / double(wet_live) * double(surplus));
            const std::uint64_t share = upto - given;
            given = upto;
            stop[c - w0] = lc > share ? lc - share : 0;
          }
          for_chunks(wet, [&](std::size_t c) {
            const std::size_t i = c - w0;
            steppers[i]->run_level(level, stop[i], cancel);
            if (steppers[i]->live_triangles() > stop[i]) dry[i] = 1;  // ran out of candidates at this level
          });
          const std::uint64_t after = live();
          const bool progress_made = after < now;
          now = after;
          if (!progress_made) break;
        }
        if (total_surplus > 0)
          report(std::min(1.0, double(removed_before + (wave_in - now)) / double(total_surplus)));
        triangles_now = nt - removed_before - (wave_in - now);
        counts();
        if (now <= target || level >= sch.max) break;
        double next = std::numeric_limits<double>::infinity();
        for (const auto& s : steppers) next = std::min(next, s->next_level());
        if (!(next < std::numeric_limits<double>::infinity())) break;
        level = std::min(std::max(level + sch.step, next), sch.max);
      }
      for_chunks(wave, [&](std::size_t c) {
        const std::size_t i = c - w0;
        engine::Output out = steppers[i]->finish();
        out.stats.target_met = now <= target;
        steppers[i].reset();
        collect(c, inputs[i], std::move(out));
        inputs[i] = ChunkInput{};
      });
      removed_before += wave_in - now;
      wave_in_before += wave_in;
      chunks_done += wn;
      triangles_now = nt - removed_before;
      counts();
      w0 = w1;
    }
  }
  if (!failure) return failure;
  if (cancel && cancel->cancelled()) return st;

  // Stitch: a vertex survives if the chunk(s) holding it kept it (a locked
  // vertex is kept by all of its chunks); new ids follow the old order.
  std::vector<std::uint8_t> keep(nv, 0);
  std::vector<float> new_error(nv, 0.0f);
  for (ChunkResult& r : results) {
    for (VertexIndex g : r.kept) keep[g] = 1;
    for (const auto& [g, e] : r.error) new_error[g] = std::max(new_error[g], e);
    add_stats(st.engine, r.stats);
    st.target_met = st.target_met && r.stats.target_met;
    st.max_final_threshold = std::max(st.max_final_threshold, r.stats.final_threshold);
    r.kept = {};
    r.error = {};
  }
  std::vector<VertexIndex> map(nv, kInvalidVertex);
  VertexIndex next = 0;
  for (std::size_t v = 0; v < nv; ++v)
    if (keep[v]) map[v] = next++;
  keep = {};
  std::vector<VertexIndex> tris;
  std::size_t total = 0;
  for (const ChunkResult& r : results) total += r.triangles.size();
  tris.reserve(total);
  for (ChunkResult& r : results) {
    for (VertexIndex g : r.triangles) tris.push_back(map[g]);
    r.triangles = {};
  }
  std::vector<float> err(next);
  for (std::size_t v = 0; v < nv; ++v)
    if (map[v] != kInvalidVertex) err[map[v]] = new_error[v];
  new_error = {};
  if (locked_out) {
    locked_out->assign(next, 0);
    for (std::size_t v = 0; v < nv; ++v)
      if (map[v] != kInvalidVertex) (*locked_out)[map[v]] = locked[v];
  }
  compact_vertices(mesh, map, next);
  mesh.triangles = std::move(tris);
  error = std::move(err);
  st.triangles_out = mesh.triangle_count();
  return st;
}

}  // namespace pare::partition
