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

struct Node {
  std::size_t begin, end;
  int depth;
};

}  // namespace

ChunkPlan plan_chunks(const Mesh& mesh, std::uint64_t max_triangles, bool shifted) {
  const std::size_t nt = mesh.triangle_count();
  ChunkPlan plan;
  plan.triangle_chunk.assign(nt, 0);
  if (max_triangles == 0 || nt <= max_triangles) {
    plan.chunk_count = nt ? 1 : 0;
    return plan;
  }
  std::vector<std::array<float, 3>> centroid(nt);
  for (std::size_t t = 0; t < nt; ++t)
    for (int k = 0; k < 3; ++k) {
      float s = 0;
      for (int j = 0; j < 3; ++j) s += mesh.positions[3 * std::size_t(mesh.triangles[3 * t + j]) + k];
      centroid[t][k] = s / 3.0f;
    }
  std::vector<std::uint32_t> order(nt);
  for (std::size_t t = 0; t < nt; ++t) order[t] = std::uint32_t(t);

  // Depth first, left before right, so chunk ids follow a fixed order.
  std::vector<Node> stack{{0, nt, 0}};
  while (!stack.empty()) {
    const Node n = stack.back();
    stack.pop_back();
    const std::size_t count = n.end - n.begin;
    if (count <= max_triangles) {
      for (std::size_t i = n.begin; i < n.end; ++i) plan.triangle_chunk[order[i]] = plan.chunk_count;
      ++plan.chunk_count;
      continue;
    }
    std::array<float, 3> lo = centroid[order[n.begin]], hi = lo;
    for (std::size_t i = n.begin; i < n.end; ++i)
      for (int k = 0; k < 3; ++k) {
        lo[k] = std::min(lo[k], centroid[order[i]][k]);
        hi[k] = std::max(hi[k], centroid[order[i]][k]);
      }
    int axis = 0;
    for (int k = 1; k < 3; ++k)
      if (hi[k] - lo[k] > hi[axis] - lo[axis]) axis = k;
    // note: the shifted plan cuts every node at its tercile, not its median:
    // below the root, a median cut of a symmetric part tends to fall where
    // the first plan's did, a tercile cut does not.
    const std::size_t at = n.begin + (shifted ? count / 3 : count / 2);
    std::nth_element(order.begin() + std::ptrdiff_t(n.begin), order.begin() + std::ptrdiff_t(at),
                     order.begin() + std::ptrdiff_t(n.end), [&](std::uint32_t a, std::uint32_t b) {
                       const float ca = centroid[a][std::size_t(axis)], cb = centroid[b][std::size_t(axis)];
                       return ca < cb || (ca == cb && a < b);
                     });
    stack.push_back({at, n.end, n.depth + 1});
    stack.push_back({n.begin, at, n.depth + 1});
  }
  return plan;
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
  ChunkPassStats st;
  st.chunks = plan.chunk_count;
  const std::size_t nv = mesh.vertex_count(), nt = mesh.triangle_count();
  st.triangles_in = nt;
  if (error.size() != nv) error.assign(nv, 0.0f);
  const std::vector<std::uint8_t> locked = shared_vertices(mesh, plan);
  for (std::uint8_t l : locked) st.locked_vertices += l;

  // Triangles grouped by chunk, in their input order within each chunk.
  const std::size_t nc = plan.chunk_count;
  std::vector<std::size_t> first(nc + 1, 0);
  for (std::size_t t = 0; t < nt; ++t) ++first[plan.triangle_chunk[t] + 1];
  for (std::size_t c = 0; c < nc; ++c) first[c + 1] += first[c];
  std::vector<std::uint32_t> by_chunk(nt);
  {
    std::vector<std::size_t> at(first.begin(), first.end() - 1);
    for (std::size_t t = 0; t < nt; ++t) by_chunk[at[plan.triangle_chunk[t]]++] = std::uint32_t(t);
  }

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
  auto extract = [&](std::size_t c, ChunkInput& ci) {
    const std::size_t t0 = first[c], t1 = first[c + 1];
    ci.global.reserve(3 * (t1 - t0));
    for (std::size_t i = t0; i < t1; ++i)
      for (int j = 0; j < 3; ++j) ci.global.push_back(mesh.triangles[3 * std::size_t(by_chunk[i]) + j]);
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
    ci.tris.reserve(3 * (t1 - t0));
    for (std::size_t i = t0; i < t1; ++i)
      for (int j = 0; j < 3; ++j) {
        const VertexIndex g = mesh.triangles[3 * std::size_t(by_chunk[i]) + j];
        ci.tris.push_back(VertexIndex(std::lower_bound(ci.global.begin(), ci.global.end(), g) - ci.global.begin()));
      }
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
  std::vector<std::uint32_t> all(nc);
  for (std::size_t c = 0; c < nc; ++c) all[c] = std::uint32_t(c);
  std::mutex progress_mutex;
  auto report = [&](double f) {
    if (!progress) return;
    std::lock_guard<std::mutex> lock_progress(progress_mutex);
    progress("decimate", f);
  };

  if (pass.target_triangles == 0 || nt <= pass.target_triangles) {
    // Fixed thresholds (or nothing to remove): every chunk on its own.
    std::atomic<std::uint64_t> done{0};
    for_chunks(all, [&](std::size_t c) {
      if (cancel && cancel->cancelled()) return;
      ChunkInput ci;
      extract(c, ci);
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
      collect(c, ci, std::move(out));
      report(double(++done) / double(nc));
    });
  } else {
    // Target mode: all chunks climb one threshold schedule together, so no
    // chunk reaches errors the others never see. At each level the surplus
    // still to remove is shared out by live triangles; a chunk that fills its
    // share while it still has candidates gets another share at the same
    // level, and the level rises only when every chunk has run dry at it.
    std::vector<ChunkInput> inputs(nc);
    std::vector<std::unique_ptr<engine::Stepper>> steppers(nc);
    engine::Parameters p = params;
    p.target_triangles = pass.target_triangles;
    const engine::Schedule sch = engine::target_schedule(p, diagonal);
    for_chunks(all, [&](std::size_t c) {
      extract(c, inputs[c]);
      engine::Input in = inputs[c].input();
      in.reference_diagonal = diagonal;
      steppers[c] = std::make_unique<engine::Stepper>(in, p, sch.initial);
    });
    auto live = [&] {
      std::uint64_t n = 0;
      for (const auto& s : steppers) n += s->live_triangles();
      return n;
    };
    std::vector<std::uint64_t> stop(nc, 0);
    std::vector<std::uint8_t> dry(nc, 0);
    double level = sch.initial;
    std::uint64_t now = live();
    const std::uint64_t target = pass.target_triangles;
    while (now > target && !(cancel && cancel->cancelled())) {
      std::fill(dry.begin(), dry.end(), 0);
      for (;;) {
        std::vector<std::uint32_t> wet;
        std::uint64_t wet_live = 0;
        for (std::size_t c = 0; c < nc; ++c)
          if (!dry[c]) {
            wet.push_back(std::uint32_t(c));
            wet_live += steppers[c]->live_triangles();
          }
        if (wet.empty() || now <= target || wet_live == 0) break;
        const std::uint64_t surplus = now - target;
        std::uint64_t cum = 0, given = 0;
        for (std::uint32_t c : wet) {
          const std::uint64_t lc = steppers[c]->live_triangles();
          cum += lc;
          // note: in double, exact enough and the same on every run.
          const auto upto = std::uint64_t(double(cum) / double(wet_live) * double(surplus));
          const std::uint64_t share = upto - given;
          given = upto;
          stop[c] = lc > share ? lc - share : 0;
        }
        for_chunks(wet, [&](std::size_t c) {
          steppers[c]->run_level(level, stop[c], cancel);
          if (steppers[c]->live_triangles() > stop[c]) dry[c] = 1;  // ran out of candidates at this level
        });
        const std::uint64_t after = live();
        const bool progress_made = after < now;
        now = after;
        if (!progress_made) break;
      }
      report(nt > target ? double(nt - now) / double(nt - target) : 1.0);
      if (now <= target || level >= sch.max) break;
      double next = std::numeric_limits<double>::infinity();
      for (const auto& s : steppers) next = std::min(next, s->next_level());
      if (!(next < std::numeric_limits<double>::infinity())) break;
      level = std::min(std::max(level + sch.step, next), sch.max);
    }
    for_chunks(all, [&](std::size_t c) {
      engine::Output out = steppers[c]->finish();
      out.stats.target_met = now <= target;
      steppers[c].reset();
      collect(c, inputs[c], std::move(out));
      inputs[c] = ChunkInput{};
    });
  }
  if (cancel && cancel->cancelled()) return st;

  // Stitch: a vertex survives if the chunk(s) holding it kept it (a locked
  // vertex is kept by all of its chunks); new ids follow the old order.
  std::vector<std::uint8_t> keep(nv, 0);
  std::vector<float> new_error(nv, 0.0f);
  for (const ChunkResult& r : results) {
    for (VertexIndex g : r.kept) keep[g] = 1;
    for (const auto& [g, e] : r.error) new_error[g] = std::max(new_error[g], e);
    add_stats(st.engine, r.stats);
    st.target_met = st.target_met && r.stats.target_met;
    st.max_final_threshold = std::max(st.max_final_threshold, r.stats.final_threshold);
  }
  std::vector<VertexIndex> map(nv, kInvalidVertex);
  VertexIndex next = 0;
  for (std::size_t v = 0; v < nv; ++v)
    if (keep[v]) map[v] = next++;
  std::vector<VertexIndex> tris;
  std::size_t total = 0;
  for (const ChunkResult& r : results) total += r.triangles.size();
  tris.reserve(total);
  for (const ChunkResult& r : results)
    for (VertexIndex g : r.triangles) tris.push_back(map[g]);
  std::vector<float> err(next);
  for (std::size_t v = 0; v < nv; ++v)
    if (map[v] != kInvalidVertex) err[map[v]] = new_error[v];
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
