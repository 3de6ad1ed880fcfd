// Output goes through a temporary beside the target and a rename: a failed
// write leaves an existing file byte for byte as it was and no temporary behind.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/resource.h>

#include <limits>

#include "common/shapes.h"
#include "io/io_test_util.h"
#include "pare/io/mesh_io.h"

using namespace pare;

namespace {

const std::string kOld = "the previous contents, which must survive\n";

io::WriteOptions opts(io::Encoding e) {
  io::WriteOptions o;
  o.encoding = e;
  return o;
}

// Limits the size of files this process may write; SIGXFSZ is ignored so the
// write fails with EFBIG instead of killing the test.
class FileSizeLimit {
 public:
  explicit FileSizeLimit(rlim_t bytes) {
    ::getrlimit(RLIMIT_FSIZE, &old_);
    old_handler_ = ::signal(SIGXFSZ, SIG_IGN);
    rlimit r = old_;
    r.rlim_cur = bytes;
    ok_ = ::setrlimit(RLIMIT_FSIZE, &r) == 0;
  }
  ~FileSizeLimit() {
    ::setrlimit(RLIMIT_FSIZE, &old_);
    ::signal(SIGXFSZ, old_handler_);
  }
  bool ok() const { return ok_; }

 private:
  rlimit old_{};
  sighandler_t old_handler_;
  bool ok_ = false;
};

}  // namespace

TEST(AtomicWrite, SuccessfulWriteReplacesTheFileAndLeavesNoTemporary) {
  test::ScratchDir dir;
  const std::string path = dir.file("out.ply");
  test::write_file_bytes(path, kOld);
  const Mesh m = test::icosphere(2);
  ASSERT_TRUE(io::write_mesh(m, path));
  EXPECT_EQ(test::read_file_bytes(path), *io::encode_mesh(m, io::Format::Ply));
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"out.ply"});
}

TEST(AtomicWrite, WriteFailingMidwayLeavesTheOldFileAndNoTemporary) {
  test::ScratchDir dir;
  const std::string path = dir.file("out.ply");
  test::write_file_bytes(path, kOld);
  // Several MiB of output against a 64 KiB limit: the first buffer handed to
  // the temporary file hits EFBIG.
  const Mesh m = test::icosphere(6);
  Status s;
  {
    FileSizeLimit limit(64 * 1024);
    ASSERT_TRUE(limit.ok());
    s = io::write_mesh(m, path, opts(io::Encoding::Ascii));
  }
  ASSERT_FALSE(s);
  EXPECT_EQ(s.code(), ErrorCode::IoError);
  EXPECT_EQ(s.message().rfind(path + ": write failed: ", 0), 0u) << s.message();
  EXPECT_EQ(test::read_file_bytes(path), kOld);
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"out.ply"});
}

TEST(AtomicWrite, EncoderRefusalAfterTheTemporaryExistsLeavesTheOldFileAndNoTemporary) {
  // The attribute name is only checked by the PLY encoder, after the temporary
  // was created.
  test::ScratchDir dir;
  const std::string path = dir.file("out.ply");
  test::write_file_bytes(path, kOld);
  Mesh m = test::icosphere(1);
  m.attributes.push_back(test::make_attribute("two words", AttributeSemantic::Generic, ScalarType::Float32, 1,
                                              std::vector<float>(m.vertex_count(), 1.0f)));
  const Status s = io::write_mesh(m, path);
  ASSERT_FALSE(s);
  EXPECT_EQ(s.code(), ErrorCode::InvalidArgument);
  EXPECT_EQ(test::read_file_bytes(path), kOld);
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"out.ply"});
}

TEST(AtomicWrite, RenameOntoADirectoryFailsAndRemovesTheTemporary) {
  test::ScratchDir dir;
  const std::string path = dir.file("taken.stl");
  std::filesystem::create_directory(path);
  test::write_file_bytes(path + "/inside", kOld);
  const Status s = io::write_mesh(test::icosphere(1), path);
  ASSERT_FALSE(s);
  EXPECT_EQ(s.code(), ErrorCode::IoError);
  EXPECT_EQ(s.message().rfind(path + ": rename failed: ", 0), 0u) << s.message();
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"taken.stl"});
  EXPECT_EQ(test::read_file_bytes(path + "/inside"), kOld);
}

TEST(AtomicWrite, MissingDirectoryIsAnIoErrorNamingThePath) {
  test::ScratchDir dir;
  const std::string path = dir.file("no/such/dir/out.obj");
  const Status s = io::write_mesh(test::icosphere(1), path);
  ASSERT_FALSE(s);
  EXPECT_EQ(s.code(), ErrorCode::IoError);
  EXPECT_EQ(s.message().rfind(path + ": ", 0), 0u) << s.message();
  EXPECT_TRUE(dir.entries().empty());
}

TEST(AtomicWrite, InvalidMeshesAreRefusedBeforeTheDiskIsTouched) {
  test::ScratchDir dir;
  const std::string path = dir.file("out.ply");
  test::write_file_bytes(path, kOld);
  std::vector<Mesh> bad;
  {
    Mesh m = test::icosphere(1);
    m.triangles[7] = static_cast<VertexIndex>(m.vertex_count());  // index out of range
    bad.push_back(m);
  }
  {
    Mesh m = test::icosphere(1);
    m.positions[4] = std::numeric_limits<float>::quiet_NaN();
    bad.push_back(m);
  }
  {
    Mesh m = test::icosphere(1);
    m.positions.push_back(1.0f);  // not a multiple of 3
    bad.push_back(m);
  }
  {
    Mesh m = test::icosphere(1);
    m.attributes.push_back(test::make_attribute("short", AttributeSemantic::Generic, ScalarType::Float32, 1,
                                                std::vector<float>(3, 1.0f)));  // too few values
    bad.push_back(m);
  }
  for (const Mesh& m : bad) {
    const Status s = io::write_mesh(m, path);
    EXPECT_EQ(s.code(), ErrorCode::InvalidArgument) << s.message();
    EXPECT_EQ(test::read_file_bytes(path), kOld);
    EXPECT_EQ(dir.entries(), std::vector<std::string>{"out.ply"});
  }
  // encode_mesh runs the same check.
  EXPECT_EQ(io::encode_mesh(bad[1], io::Format::Obj).status().code(), ErrorCode::InvalidArgument);
}

TEST(AtomicWrite, BigEndianStlIsRefusedBeforeTheDiskIsTouched) {
  test::ScratchDir dir;
  const Status s = io::write_mesh(test::icosphere(1), dir.file("out.stl"), opts(io::Encoding::BinaryBigEndian));
  EXPECT_EQ(s.code(), ErrorCode::InvalidArgument);
  EXPECT_TRUE(dir.entries().empty());
}

TEST(AtomicWrite, WriteFileAtomicallyReplacesBytesAndFailsCleanly) {
  test::ScratchDir dir;
  const std::string path = dir.file("data.bin");
  test::write_file_bytes(path, kOld);
  ASSERT_TRUE(io::write_file_atomically(path, std::string("\0new\xff", 5)));
  EXPECT_EQ(test::read_file_bytes(path), std::string("\0new\xff", 5));
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"data.bin"});

  const std::string big(256 * 1024, 'x');
  Status s;
  {
    FileSizeLimit limit(4096);
    ASSERT_TRUE(limit.ok());
    s = io::write_file_atomically(path, big);
  }
  EXPECT_EQ(s.code(), ErrorCode::IoError);
  EXPECT_EQ(test::read_file_bytes(path), std::string("\0new\xff", 5));
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"data.bin"});

  EXPECT_EQ(io::write_file_atomically("", "x").code(), ErrorCode::InvalidArgument);
  EXPECT_EQ(io::write_file_atomically(dir.file(".."), "x").code(), ErrorCode::InvalidArgument);
}

TEST(AtomicWrite, RelativePathWritesInTheWorkingDirectory) {
  test::ScratchDir dir;
  const auto cwd = std::filesystem::current_path();
  std::filesystem::current_path(dir.path());
  const Status s = io::write_mesh(test::icosphere(1), "rel.obj");
  std::filesystem::current_path(cwd);
  ASSERT_TRUE(s) << s.message();
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"rel.obj"});
}
