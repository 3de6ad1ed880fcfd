#include "input_check.h"

#include <fcntl.h>
#include <linux/magic.h>
#include <sys/stat.h>
#include <sys/statfs.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <climits>
#include <cstring>
#include <filesystem>

#include "pare/io/sniff.h"
#include "util.h"

namespace pare::server::detail {
namespace {

namespace fs = std::filesystem;

// Kernel and pseudo file systems: their "files" are interfaces (a process's
// memory, a device's registers), never data a job should read.
constexpr std::array<long, 15> kPseudoFs = {PROC_SUPER_MAGIC,
                                            SYSFS_MAGIC,
                                            DEBUGFS_MAGIC,
                                            TRACEFS_MAGIC,
                                            SECURITYFS_MAGIC,
                                            CGROUP_SUPER_MAGIC,
                                            CGROUP2_SUPER_MAGIC,
                                            DEVPTS_SUPER_MAGIC,
                                            0x62656570 /* configfs */,
                                            BPF_FS_MAGIC,
                                            PSTOREFS_MAGIC,
                                            EFIVARFS_MAGIC,
                                            SELINUX_MAGIC,
                                            0x65735543 /* fusectl */,
                                            BINFMTFS_MAGIC};
constexpr std::array<std::string_view, 3> kPseudoDirs = {"/proc", "/sys", "/dev"};

// A DICOM folder is searched this far for one file with the DICM magic.
constexpr int kDicomProbeFiles = 256;

bool under(std::string_view path, std::string_view dir) {
  if (dir == "/") return true;
  return path.size() >= dir.size() && path.substr(0, dir.size()) == dir &&
         (path.size() == dir.size() || path[dir.size()] == '/');
}

bool pseudo_fs(int fd) {
  struct statfs s {};
  if (::fstatfs(fd, &s) != 0) return false;
  for (long magic : kPseudoFs)
    if (static_cast<long>(s.f_type) == magic) return true;
  return false;
}

bool refuse(InputRefusal* r, int status, std::string message) {
  *r = InputRefusal{status, std::move(message)};
  return false;
}

std::string lower_ext(const std::string& path) {
  std::string base = fs::path(path).filename().string();
  std::string low;
  for (char c : base) low.push_back(char(std::tolower(static_cast<unsigned char>(c))));
  if (low == "dicomdir") return low;
  if (low.size() > 7 && low.substr(low.size() - 7) == ".nii.gz") return "nii.gz";
  const std::size_t dot = low.rfind('.');
  return dot == std::string::npos ? "" : low.substr(dot + 1);
}

// What the extension promises, in sniff_format's words ("" = none: the mesh reader sniffs).
std::string_view expected_format(const std::string& ext) {
  for (std::string_view f : {"ply", "stl", "obj", "drc", "pdrc", "glb"})
    if (ext == f) return f;
  if (ext == "nii" || ext == "nii.gz") return "nifti";
  if (ext == "nrrd" || ext == "nhdr") return "nrrd";
  if (ext == "dicomdir") return "dicom";
  return "";
}

bool sniffable_without_extension(std::string_view f) {
  return f == "ply" || f == "stl" || f == "drc" || f == "pdrc" || f == "glb";
}

// The head of an open file and what it says; "" when unreadable or none.
std::string_view sniff_fd(int fd, std::uint64_t size, bool obj_allowed, std::size_t* got) {
  std::array<std::byte, io::kSniffBytes> head{};
  *got = 0;
  while (*got < head.size()) {
    const ssize_t n = ::read(fd, head.data() + *got, head.size() - *got);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    *got += std::size_t(n);
  }
  return io::sniff_format({head.data(), *got}, size, obj_allowed);
}

// The format rule on an open regular file named `shown`, stored under `ext`.
bool check_content(int fd, std::uint64_t size, const std::string& shown, const std::string& ext,
                   InputRefusal* refusal) {
  const std::string_view want = expected_format(ext);
  std::size_t got = 0;
  const std::string_view is = sniff_fd(fd, size, want == "obj", &got);
  if (got == 0) return refuse(refusal, 415, shown + ": the file is empty");
  if (!want.empty() && is != want)
    return refuse(refusal, 415,
                  shown + ": named " + (ext == "dicomdir" ? std::string("DICOMDIR") : "." + ext) +
                      " but its first bytes are not " + std::string(want) +
                      (is.empty() ? "" : " (they look like " + std::string(is) + ")"));
  if (want.empty() && !sniffable_without_extension(is))
    return refuse(
        refusal, 415,
        shown + ": its first bytes are not a format pare reads" +
            (is.empty()
                 ? std::string(" (PLY, STL, Draco, chunked Draco, glTF binary; OBJ and volumes by "
                               "their extension: .obj, .nii, .nii.gz, .nrrd, .nhdr, or a DICOM folder)")
                 : " without an extension (they look like " + std::string(is) + "; name the file by its format)"));
  return true;
}

bool has_dicom_magic(const fs::path& p) {
  const int fd = ::open(p.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOCTTY);
  if (fd < 0) return false;
  struct stat st {};
  char head[132] = {};
  const bool ok = ::fstat(fd, &st) == 0 && S_ISREG(st.st_mode) && ::pread(fd, head, sizeof head, 0) == 132 &&
                  std::memcmp(head + 128, "DICM", 4) == 0;
  ::close(fd);
  return ok;
}

bool check_dicom_folder(const std::string& dir, const std::string& shown, InputRefusal* refusal) {
  std::error_code ec;
  int looked = 0;
  for (fs::recursive_directory_iterator it(dir, fs::directory_options::skip_permission_denied, ec), end;
       !ec && it != end && looked < kDicomProbeFiles; it.increment(ec)) {
    if (!it->is_regular_file(ec)) continue;
    ++looked;
    if (has_dicom_magic(it->path())) return true;
  }
  return refuse(refusal, 415,
                shown + ": a folder, but none of its first " + std::to_string(looked) +
                    " files is DICOM (a job's input is a mesh or volume file, or a DICOM folder)");
}

}  // namespace

Result<std::vector<std::string>> resolve_allowed_dirs(const std::vector<std::string>& dirs) {
  std::vector<std::string> out;
  for (const std::string& d : dirs) {
    char resolved[PATH_MAX];
    if (d.empty() || !::realpath(d.c_str(), resolved))
      return Status(ErrorCode::InvalidArgument, "--allow '" + d + "': " + errno_text(errno));
    struct stat st {};
    if (::stat(resolved, &st) != 0 || !S_ISDIR(st.st_mode))
      return Status(ErrorCode::InvalidArgument, "--allow '" + d + "': not a directory");
    out.emplace_back(resolved);
  }
  return out;
}

std::string describe_allowed_dirs(const std::vector<std::string>& allowed) {
  if (allowed.empty()) return "any directory this user can read (no --allow)";
  std::string s;
  for (const std::string& d : allowed) s.append(s.empty() ? "" : ", ").append(d);
  return s;
}

bool check_job_input(const std::string& path, const std::vector<std::string>& allowed, std::string* resolved_out,
                     InputRefusal* refusal) {
  const std::string shown = "input '" + path + "'";
  if (path.empty() || path[0] != '/') return refuse(refusal, 400, shown + ": must be an absolute path");
  if (path.size() >= PATH_MAX) return refuse(refusal, 400, "input: path longer than " + std::to_string(PATH_MAX));
  if (path.find('\0') != std::string::npos) return refuse(refusal, 400, "input: the path holds a NUL byte");
  char buf[PATH_MAX];
  if (!::realpath(path.c_str(), buf)) return refuse(refusal, 400, shown + ": " + errno_text(errno));
  const std::string resolved = buf;
  const std::string as = resolved == path ? "" : " (" + resolved + ")";
  for (std::string_view d : kPseudoDirs)
    if (under(resolved, d))
      return refuse(refusal, 400,
                    shown + as + ": under " + std::string(d) + ", a kernel file system, not a file pare reads");
  if (!allowed.empty()) {
    bool inside = false;
    for (const std::string& d : allowed) inside = inside || under(resolved, d);
    if (!inside)
      return refuse(refusal, 403,
                    shown + as + ": outside the directories jobs may read (" + describe_allowed_dirs(allowed) + ")");
  }
  struct stat st {};
  if (::stat(resolved.c_str(), &st) != 0) return refuse(refusal, 400, shown + ": " + errno_text(errno));
  if (S_ISDIR(st.st_mode)) {
    if (::access(resolved.c_str(), R_OK | X_OK) != 0) return refuse(refusal, 400, shown + ": " + errno_text(errno));
    if (!check_dicom_folder(resolved, shown, refusal)) return false;
    *resolved_out = resolved;
    return true;
  }
  if (!S_ISREG(st.st_mode)) return refuse(refusal, 400, shown + ": not a regular file");
  // note: O_NONBLOCK so that a FIFO swapped in after the stat cannot hang the open.
  const int fd = ::open(resolved.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOCTTY);
  if (fd < 0) return refuse(refusal, 400, shown + ": " + errno_text(errno));
  struct stat fst {};
  bool ok = ::fstat(fd, &fst) == 0 && S_ISREG(fst.st_mode);
  if (!ok)
    refuse(refusal, 400, shown + ": not a regular file");
  else if (pseudo_fs(fd))
    ok = refuse(refusal, 400, shown + as + ": on a kernel file system, not a file pare reads");
  else
    ok = check_content(fd, std::uint64_t(fst.st_size), shown, lower_ext(resolved), refusal);
  ::close(fd);
  if (ok) *resolved_out = resolved;
  return ok;
}

bool check_uploaded_input(const std::string& path, const std::string& extension, InputRefusal* refusal) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) return refuse(refusal, 500, "upload: " + errno_text(errno));
  struct stat st {};
  const bool ok = ::fstat(fd, &st) == 0 && check_content(fd, std::uint64_t(st.st_size), "upload", extension, refusal);
  ::close(fd);
  return ok;
}

}  // namespace pare::server::detail
