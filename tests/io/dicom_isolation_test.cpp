// GDCM runs in a separate process: a crash, an abort or an overrun there is an
// error naming the file, never pare's end. Here: the worker process itself
// (crash, timeout, a forked parent, large replies), and the inputs the DICOM
// fuzzer found, each drawn byte by byte so that nothing binary is committed.
#include <gtest/gtest.h>

#include <unistd.h>

#include <chrono>
#include <csignal>
#include <functional>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include <sys/wait.h>

#include "io/io_test_util.h"
#include "isolated.h"
#include "pare/io/dicom.h"

namespace pare::test {
namespace {

using io::detail::IsolatedWorker;

// "abort" aborts, "segv" dies by SIGSEGV, "sleep" never answers, "pid" answers its pid; anything else echoes.
std::string serve(std::string_view req) {
  if (req == "abort") std::abort();
  if (req == "segv") std::raise(SIGSEGV);
  if (req == "sleep") std::this_thread::sleep_for(std::chrono::hours(1));
  if (req == "pid") return std::to_string(::getpid());
  return std::string(req);
}

TEST(IsolatedWorker, RepliesComeBackWhole) {
  IsolatedWorker w(serve, "the decoder");
  const std::string big(3 << 20, 'x');  // larger than a socket buffer, both ways
  auto r = w.call(big, "big.dcm", 30, big.size());
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_EQ(r.value(), big);
  auto again = w.call("pid", "a.dcm", 30, 64);
  ASSERT_TRUE(again);
  EXPECT_NE(again.value(), std::to_string(::getpid()));  // it ran in the child
  EXPECT_EQ(again.value(), std::to_string(w.child()));   // the same child serves every call
}

TEST(IsolatedWorker, AnAbortIsAnErrorNamingTheFileAndTheNextCallWorks) {
  IsolatedWorker w(serve, "the decoder");
  auto r = w.call("abort", "ct/IM0042", 30, 64);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.status().code(), ErrorCode::InvalidInput);
  EXPECT_NE(r.status().message().find("ct/IM0042: the decoder crashed on it (signal 6"), std::string::npos)
      << r.status().message();
  auto s = w.call("segv", "ct/IM0043", 30, 64);
  ASSERT_FALSE(s);
  // note: under ASan its own SEGV report may end the child with an exit status instead of the signal.
  EXPECT_NE(s.status().message().find("ct/IM0043: the decoder"), std::string::npos) << s.status().message();
  EXPECT_NE(s.status().message().find("the file is damaged or hostile"), std::string::npos) << s.status().message();
  auto next = w.call("still here", "ct/IM0044", 30, 64);
  ASSERT_TRUE(next) << next.status().message();
  EXPECT_EQ(next.value(), "still here");
}

TEST(IsolatedWorker, AnOverrunIsStoppedAtTheTimeout) {
  IsolatedWorker w(serve, "the decoder");
  const auto t0 = std::chrono::steady_clock::now();
  auto r = w.call("sleep", "slow.dcm", 0.3, 64);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_FALSE(r);
  EXPECT_NE(r.status().message().find("slow.dcm: the decoder did not finish within 0.3 s"), std::string::npos)
      << r.status().message();
  EXPECT_GE(s, 0.29);
  EXPECT_LT(s, 20.0);
  auto next = w.call("ok", "next.dcm", 30, 64);
  ASSERT_TRUE(next) << next.status().message();
}

TEST(IsolatedWorker, AReplyLargerThanAskedIsRefused) {
  IsolatedWorker w(serve, "the decoder");
  auto r = w.call(std::string(1000, 'y'), "a.dcm", 30, 999);
  ASSERT_FALSE(r);
  EXPECT_NE(r.status().message().find("a 1000-byte reply, more than the 999 expected"), std::string::npos)
      << r.status().message();
}

// A fork of the parent (a test harness, a daemon's worker) must not talk to the parent's child.
TEST(IsolatedWorker, AForkedParentStartsItsOwnChild) {
  IsolatedWorker w(serve, "the decoder");
  auto first = w.call("pid", "a.dcm", 30, 64);
  ASSERT_TRUE(first);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    auto r = w.call("pid", "a.dcm", 30, 64);
    ::_exit(r && r.value() != first.value() ? 0 : 1);
  }
  int st = 0;
  ASSERT_EQ(::waitpid(pid, &st, 0), pid);
  EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0);
  auto mine = w.call("pid", "a.dcm", 30, 64);
  ASSERT_TRUE(mine);
  EXPECT_EQ(mine.value(), first.value());
}

// ---- The fuzzer's reproducers, drawn element by element. ----

struct El {
  std::uint16_t group, element;
  std::string vr, value;
};

std::string us(std::uint16_t v) { return {char(v & 0xff), char(v >> 8)}; }

// Explicit VR little endian (PS3.5 7.1.2); values padded to even length.
void put(std::string& out, const El& e) {
  std::string v = e.value;
  if (v.size() % 2) v.push_back(e.vr == "UI" ? '\0' : ' ');
  auto u16 = [&](std::uint16_t x) { out += us(x); };
  u16(e.group), u16(e.element);
  out += e.vr;
  if (e.vr == "OB" || e.vr == "OW" || e.vr == "SQ" || e.vr == "UN" || e.vr == "UT") {
    u16(0), u16(std::uint16_t(v.size() & 0xffff)), u16(std::uint16_t(v.size() >> 16));
  } else {
    u16(std::uint16_t(v.size()));
  }
  out += v;
}

// A 4 x 3 int16 CT slice at z; `edit` changes its elements first.
std::string slice(double z, const std::function<void(std::vector<El>&)>& edit = {},
                  const std::string& syntax = "1.2.840.10008.1.2.1") {
  std::string meta;
  put(meta, {0x0002, 0x0001, "OB", std::string("\0\1", 2)});
  put(meta, {0x0002, 0x0002, "UI", "1.2.840.10008.5.1.4.1.1.2"});
  put(meta, {0x0002, 0x0003, "UI", "1.2.3.4.5." + std::to_string(int(z * 10))});
  put(meta, {0x0002, 0x0010, "UI", syntax});
  std::string out(128, '\0');
  out += "DICM";
  put(out, {0x0002, 0x0000, "UL", us(std::uint16_t(meta.size())) + us(0)});
  out += meta;
  std::string pixels;
  for (int n = 0; n < 12; ++n) pixels += us(std::uint16_t(n * 300));
  std::vector<El> els = {
      {0x0008, 0x0016, "UI", "1.2.840.10008.5.1.4.1.1.2"},
      {0x0008, 0x0060, "CS", "CT"},
      {0x0020, 0x000e, "UI", "1.2.3.4"},
      {0x0020, 0x0032, "DS", "-10\\20.5\\" + std::to_string(z)},
      {0x0020, 0x0037, "DS", "1\\0\\0\\0\\1\\0"},
      {0x0028, 0x0002, "US", us(1)},
      {0x0028, 0x0004, "CS", "MONOCHROME2"},
      {0x0028, 0x0010, "US", us(3)},
      {0x0028, 0x0011, "US", us(4)},
      {0x0028, 0x0030, "DS", "0.5\\0.7"},
      {0x0028, 0x0100, "US", us(16)},
      {0x0028, 0x0101, "US", us(12)},
      {0x0028, 0x0102, "US", us(11)},
      {0x0028, 0x0103, "US", us(1)},
      {0x0028, 0x1052, "DS", "-1024"},
      {0x0028, 0x1053, "DS", "1"},
      {0x7fe0, 0x0010, "OW", pixels},
  };
  if (edit) edit(els);
  for (const El& e : els) put(out, e);
  return out;
}

Result<Volume> read_slices(const std::vector<std::string>& bytes) {
  std::vector<io::DicomMemoryFile> files;
  for (std::size_t k = 0; k < bytes.size(); ++k) files.push_back({"slice-" + std::to_string(k), as_bytes(bytes[k])});
  return io::read_dicom_from_memory(files, "folder");
}

void set(std::vector<El>& els, std::uint16_t g, std::uint16_t e, std::string vr, std::string value) {
  for (El& el : els)
    if (el.group == g && el.element == e) {
      el.vr = std::move(vr), el.value = std::move(value);
      return;
    }
  auto at = std::find_if(els.begin(), els.end(), [&](const El& el) { return std::pair{el.group, el.element} > std::pair{g, e}; });
  els.insert(at, {g, e, std::move(vr), std::move(value)});
}

// The drawn slices are good ones, so each edit below is the only thing wrong.
TEST(DicomFuzzRegression, TheDrawnSlicesRead) {
  auto v = read_slices({slice(1), slice(0), slice(2)});
  ASSERT_TRUE(v) << v.status().message();
  EXPECT_EQ(v->dims, (std::array<std::uint64_t, 3>{4, 3, 3}));
  EXPECT_EQ(v->raw(5), 1500);  // pixel 5 of the lowest slice
}

::testing::AssertionResult refused_naming(const Result<Volume>& r, const std::string& file, const std::string& what) {
  if (r) return ::testing::AssertionFailure() << "accepted";
  const std::string& m = r.status().message();
  if (m.rfind(file + ": ", 0) != 0) return ::testing::AssertionFailure() << "does not start with " << file << ": " << m;
  if (m.find(what) == std::string::npos) return ::testing::AssertionFailure() << "does not say '" << what << "': " << m;
  return ::testing::AssertionSuccess() << m;
}

// Run 1 of the fuzzer: GDCM allocated 842 MB for an element whose VR is not one
// of PS3.5's (it reads an unknown VR with its own length rule).
TEST(DicomFuzzRegression, UnknownVrIsRefusedBeforeGdcmSizesIt) {
  auto r = read_slices({slice(0), slice(1, [](auto& els) { set(els, 0x0009, 0x0010, "Z\x01", "abcd"); })});
  EXPECT_TRUE(refused_naming(r, "slice-1", "byte 284: invalid VR in element (0009,0010)"));
}

// ...and the same with a transfer syntax the walk does not know the framing of.
TEST(DicomFuzzRegression, UnknownTransferSyntaxIsRefused) {
  auto r = read_slices({slice(0, {}, "1.2.840.10008.1.2.9")});
  EXPECT_TRUE(refused_naming(r, "slice-0", "transfer syntax '1.2.840.10008.1.2.9' is not supported"));
  EXPECT_EQ(r.status().code(), ErrorCode::Unsupported);
}

// Run 2: GDCM asserts (gdcmAttribute.h) on a RescaleSlope whose VR is not DS.
TEST(DicomFuzzRegression, RescaleSlopeWithAnotherVrIsRefused) {
  auto r = read_slices({slice(0, [](auto& els) { set(els, 0x0028, 0x1053, "US", us(2)); })});
  EXPECT_TRUE(refused_naming(r, "slice-0", "element (0028,1053) has VR US, not DS"));
}

// Run 3: GDCM's PixmapReader asserts on a RecognitionCode that is not ACR-NEMA's.
TEST(DicomFuzzRegression, RecognitionCodeIsRefused) {
  auto r = read_slices({slice(0, [](auto& els) { set(els, 0x0008, 0x0010, "SH", "XYZ"); })});
  EXPECT_TRUE(refused_naming(r, "slice-0", "an ACR-NEMA RecognitionCode (0008,0010) is not supported"));
}

// Today's 10-minute run: GDCM asserts (gdcmAttribute.h:445) on a FrameIncrementPointer
// (0028,0009) whose VR is not AT. The walk lets it through; GDCM aborts in its own
// process, and the read fails naming the slice while pare lives on.
TEST(DicomFuzzRegression, GdcmAbortOnFrameIncrementPointerIsAnErrorNamingTheSlice) {
  const std::string bad = slice(1, [](auto& els) { set(els, 0x0028, 0x0009, "US", us(0x0018)); });
  auto r = read_slices({slice(0), bad, slice(2)});
  EXPECT_TRUE(refused_naming(r, "slice-1", "GDCM crashed on it (signal 6"));
  EXPECT_EQ(r.status().code(), ErrorCode::InvalidInput);
  // The next read gets a fresh GDCM process.
  auto good = read_slices({slice(0), slice(1), slice(2)});
  EXPECT_TRUE(good) << good.status().message();
}

}  // namespace
}  // namespace pare::test
