// Spilled chunks read back exactly what was appended, leave nothing behind,
// and a full disk is an error that names the spill file, never a crash.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <thread>

#include "pare/partition/store.h"

using namespace pare;
using namespace pare::partition;

namespace {

std::filesystem::path scratch(const char* name) {
  auto p =
      std::filesystem::temp_directory_path() / (std::string("pare_store_") + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p;
}

std::vector<VertexIndex> triangles_for(ChunkId c, std::size_t n) {
  std::vector<VertexIndex> t(3 * n);
  for (std::size_t i = 0; i < t.size(); ++i) t[i] = VertexIndex(c * 1000003u + i * 7u);
  return t;
}

}  // namespace

TEST(TriangleStore, SortedBlocksReadBackAsTheirChunksParts) {
  const auto dir = scratch("blocks");
  auto disk = disk_store(4, dir.string());
  ASSERT_TRUE(disk) << disk.status().message();
  auto mem = memory_store(4);
  for (TriangleStore* s : {disk.value().get(), mem.get()}) {
    std::vector<std::vector<VertexIndex>> want(4);
    for (int round = 0; round < 3; ++round) {
      // Chunk 2 has no part in this block; chunk 1 also gets a plain append.
      auto block = std::make_shared<SortedBlock>();
      std::uint64_t end = 0;
      for (ChunkId c = 0; c < 4; ++c) {
        const std::size_t n = c == 2 ? 0 : 500 + 300 * c + 100 * std::size_t(round);
        const auto t = triangles_for(c + 10 * ChunkId(round), n);
        block->ids.insert(block->ids.end(), t.begin(), t.end());
        want[c].insert(want[c].end(), t.begin(), t.end());
        end += n;
        block->end.push_back(end);
      }
      ASSERT_TRUE(s->append(std::move(block)));
      const auto extra = triangles_for(99, 7);
      ASSERT_TRUE(s->append(1, extra));
      want[1].insert(want[1].end(), extra.begin(), extra.end());
    }
    ASSERT_TRUE(s->seal());
    // Dropping a chunk leaves the others' parts of the same blocks whole.
    s->drop(0);
    for (ChunkId c = 1; c < 4; ++c) {
      EXPECT_EQ(s->triangles(c), want[c].size() / 3);
      std::vector<VertexIndex> back;
      ASSERT_TRUE(s->load(c, back));
      EXPECT_EQ(back, want[c]) << "chunk " << c;
    }
  }
}

TEST(TriangleStore, DiskAndMemoryStoresGiveBackWhatWasAppended) {
  const auto dir = scratch("roundtrip");
  auto disk = disk_store(5, dir.string());
  ASSERT_TRUE(disk) << disk.status().message();
  auto mem = memory_store(5);
  for (TriangleStore* s : {disk.value().get(), mem.get()}) {
    // Interleaved appends, larger than a chunk's write buffer.
    for (int round = 0; round < 3; ++round)
      for (ChunkId c = 0; c < 5; ++c) {
        const auto t = triangles_for(c, 2000 + 1000 * c);
        ASSERT_TRUE(s->append(c, t));
      }
    ASSERT_TRUE(s->seal());
    for (ChunkId c = 0; c < 5; ++c) {
      EXPECT_EQ(s->triangles(c), 3u * (2000 + 1000 * c));
      std::vector<VertexIndex> back;
      ASSERT_TRUE(s->load(c, back));
      const auto t = triangles_for(c, 2000 + 1000 * c);
      std::vector<VertexIndex> want;
      for (int round = 0; round < 3; ++round) want.insert(want.end(), t.begin(), t.end());
      EXPECT_EQ(back, want) << "chunk " << c;
    }
  }
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir), {}), 1) << "one spill directory while alive";
  disk.value().reset();
  EXPECT_TRUE(std::filesystem::is_empty(dir)) << "the spill directory outlived its store";
  std::filesystem::remove_all(dir);
}

TEST(TriangleStore, AMissingParentIsAnIoErrorNamingIt) {
  auto s = disk_store(2, "/nonexistent-pare-dir/sub");
  ASSERT_FALSE(s);
  EXPECT_EQ(s.status().code(), ErrorCode::IoError);
  EXPECT_NE(s.status().message().find("/nonexistent-pare-dir/sub"), std::string::npos) << s.status().message();
}

// A full disk, made with the file-size limit (SIGXFSZ ignored, so a write past
// it fails with EFBIG as it would with ENOSPC), in a child process so the
// limit touches nothing else.
TEST(TriangleStore, AFullDiskFailsTheAppendAndLeavesNothingBehind) {
  const auto dir = scratch("full");
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::signal(SIGXFSZ, SIG_IGN);
    rlimit lim{256 * 1024, 256 * 1024};
    if (::setrlimit(RLIMIT_FSIZE, &lim) != 0) ::_exit(10);
    auto s = disk_store(3, dir.string());
    if (!s) ::_exit(11);
    Status failed = Status::ok();
    for (int i = 0; i < 100 && failed; ++i) failed = s.value()->append(ChunkId(i % 3), triangles_for(0, 4096));
    if (failed) failed = s.value()->seal();
    if (failed) ::_exit(12);  // no error: the limit did not bite
    const bool named = failed.code() == ErrorCode::IoError &&
                       failed.message().find("spill file") != std::string::npos &&
                       failed.message().find(dir.string()) != std::string::npos;
    s.value().reset();
    ::_exit(named ? 0 : 13);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status)) << "the child crashed";
  EXPECT_EQ(WEXITSTATUS(status), 0) << "10: setrlimit, 11: open, 12: no error, 13: error not named";
  EXPECT_TRUE(std::filesystem::is_empty(dir)) << "spill files left behind after the failure";
  std::filesystem::remove_all(dir);
}

// A chunk's vertices come back as they were put, from several threads at
// once, beside its triangles, and count in the disk use.
TEST(TriangleStore, VerticesPutFromManyThreadsComeBackAsTheyWerePut) {
  const auto dir = scratch("vertices");
  auto disk = disk_store(6, dir.string());
  ASSERT_TRUE(disk) << disk.status().message();
  auto mem = memory_store(6);
  auto vertices_for = [](ChunkId c) {
    ChunkVertices v;
    for (std::size_t i = 0; i < 1000 + 300 * c; ++i) {
      v.ids.push_back(VertexIndex(c * 5000 + 3 * i));
      for (int k = 0; k < 3; ++k) v.positions.push_back(float(c) + 0.25f * float(i + k));
      v.attributes.push_back(std::byte(i * 7 + c));
    }
    return v;
  };
  for (TriangleStore* s : {disk.value().get(), mem.get()}) {
    for (ChunkId c = 0; c < 6; ++c) ASSERT_TRUE(s->append(c, triangles_for(c, 100)));
    ASSERT_TRUE(s->seal());
    const std::uint64_t triangle_bytes = s->disk_bytes();
    std::vector<std::thread> put;
    std::vector<Status> status(6, Status::ok());
    for (ChunkId c = 0; c < 6; ++c) put.emplace_back([&, c] { status[c] = s->put_vertices(c, vertices_for(c)); });
    for (std::thread& t : put) t.join();
    for (const Status& st : status) ASSERT_TRUE(st) << st.message();
    std::uint64_t vertex_bytes = 0;
    for (ChunkId c = 0; c < 6; ++c) {
      const ChunkVertices want = vertices_for(c);
      ChunkVertices back;
      ASSERT_TRUE(s->load_vertices(c, back));
      EXPECT_EQ(back.ids, want.ids) << "chunk " << c;
      EXPECT_EQ(back.positions, want.positions) << "chunk " << c;
      EXPECT_EQ(back.attributes, want.attributes) << "chunk " << c;
      std::vector<VertexIndex> tris;
      ASSERT_TRUE(s->load(c, tris));
      EXPECT_EQ(tris, triangles_for(c, 100)) << "chunk " << c;
      vertex_bytes += 17 * want.ids.size();
    }
    if (s == disk.value().get()) {
      EXPECT_EQ(s->disk_bytes(), triangle_bytes + vertex_bytes);
    }
  }
}
