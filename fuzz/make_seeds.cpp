// Writes the fuzzers' seed corpora from tiny meshes and volumes drawn here, so
// no binary seed is committed: make_seeds OUT_DIR creates OUT_DIR/<target>/.
// Each seed is small (a few hundred bytes) and covers one form of its format.
#include <zlib.h>

#include <bit>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

#include "pare/io/draco_io.h"
#include "pare/io/mesh_io.h"

namespace {

namespace fs = std::filesystem;
using namespace pare;

int g_failures = 0;

void write(const fs::path& dir, const std::string& name, std::string_view bytes) {
  fs::create_directories(dir);
  std::ofstream out(dir / name, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), std::streamsize(bytes.size()));
  if (!out) {
    std::fprintf(stderr, "make_seeds: cannot write %s\n", (dir / name).c_str());
    ++g_failures;
  }
}

void encoded(const fs::path& dir, const std::string& name, const Mesh& m, io::Format f,
             const io::WriteOptions& o = {}) {
  Result<std::string> bytes = io::encode_mesh(m, f, o);
  if (!bytes) {
    std::fprintf(stderr, "make_seeds: %s: %s\n", name.c_str(), bytes.status().message().c_str());
    ++g_failures;
    return;
  }
  write(dir, name, bytes.value());
}

Mesh tetrahedron() {
  Mesh m;
  m.positions = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
  m.triangles = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
  return m;
}

// An open box of 2x2 quads per side minus the top: boundary and interior vertices.
Mesh grid(int n) {
  Mesh m;
  for (int y = 0; y <= n; ++y)
    for (int x = 0; x <= n; ++x)
      m.positions.insert(m.positions.end(), {float(x), float(y), float((x * y) % 3) * 0.25f});
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const VertexIndex a = VertexIndex(y * (n + 1) + x), b = a + 1, c = a + VertexIndex(n + 1), d = c + 1;
      m.triangles.insert(m.triangles.end(), {a, b, d, a, d, c});
    }
  return m;
}

template <typename T>
VertexAttribute attribute(std::string name, AttributeSemantic sem, ScalarType type, std::uint32_t comps,
                          std::vector<std::string> names, const std::vector<T>& values) {
  VertexAttribute a;
  a.name = std::move(name);
  a.semantic = sem;
  a.type = type;
  a.components = comps;
  a.component_names = std::move(names);
  a.data.resize(values.size() * sizeof(T));
  std::memcpy(a.data.data(), values.data(), a.data.size());
  return a;
}

Mesh with_attributes(Mesh m) {
  const std::size_t n = m.vertex_count();
  std::vector<std::uint8_t> rgb;
  std::vector<float> nrm, uv;
  for (std::size_t i = 0; i < n; ++i) {
    rgb.insert(rgb.end(), {std::uint8_t(i * 40), std::uint8_t(255 - i * 30), 7});
    nrm.insert(nrm.end(), {0.f, 0.f, 1.f});
    uv.insert(uv.end(), {float(i) / float(n), 0.5f});
  }
  m.attributes.push_back(
      attribute("color", AttributeSemantic::Color, ScalarType::UInt8, 3, {"red", "green", "blue"}, rgb));
  m.attributes.push_back(
      attribute("normal", AttributeSemantic::Normal, ScalarType::Float32, 3, {"nx", "ny", "nz"}, nrm));
  m.attributes.push_back(attribute("texcoord", AttributeSemantic::TexCoord, ScalarType::Float32, 2, {"u", "v"}, uv));
  return m;
}

void mesh_seeds(const fs::path& out) {
  const Mesh tet = tetrahedron(), tet_attr = with_attributes(tetrahedron()), g = grid(3);
  const io::WriteOptions ascii{.encoding = io::Encoding::Ascii};
  const io::WriteOptions big{.encoding = io::Encoding::BinaryBigEndian};
  for (const fs::path& d : {out / "ply", out / "ply_stream"}) {
    encoded(d, "tet_ascii.ply", tet, io::Format::Ply, ascii);
    encoded(d, "tet_le.ply", tet, io::Format::Ply);
    encoded(d, "tet_be.ply", tet, io::Format::Ply, big);
    encoded(d, "attr_ascii.ply", tet_attr, io::Format::Ply, ascii);
    encoded(d, "attr_le.ply", tet_attr, io::Format::Ply);
    encoded(d, "grid_le.ply", g, io::Format::Ply);
    // Faces before vertices, double coordinates, a quad, an unknown element.
    write(d, "faces_first.ply",
          "ply\nformat ascii 1.0\ncomment x\nelement face 2\nproperty list uchar int vertex_indices\n"
          "element vertex 4\nproperty double x\nproperty double y\nproperty double z\n"
          "element edge 1\nproperty int a\nend_header\n4 0 1 2 3\n3 0 2 1\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n7\n");
  }
  encoded(out / "stl", "tet_ascii.stl", tet, io::Format::Stl, ascii);
  encoded(out / "stl", "tet_bin.stl", tet, io::Format::Stl);
  encoded(out / "stl", "grid_bin.stl", g, io::Format::Stl);
  encoded(out / "obj", "tet.obj", tet, io::Format::Obj);
  encoded(out / "obj", "attr.obj", tet_attr, io::Format::Obj);
  write(out / "obj", "forms.obj",
        "# every index form\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0 0.5 0.5 0.5\nvt 0 0\nvt 1 0\nvt 1 1\nvn 0 0 1\n"
        "f 1 2 3\nf 1/1 2/2 3/3\nf 1//1 3//1 4//1\nf -4/-3/-1 -3/-2/-1 -2/-1/-1 -1/-1/-1\no part\ng grp\nl 1 2\n");
  encoded(out / "drc", "tet.drc", tet, io::Format::Drc);
  encoded(out / "drc", "attr.drc", tet_attr, io::Format::Drc, {.compression_level = 0});
  encoded(out / "drc", "grid.drc", g, io::Format::Drc, {.compression_level = 10});
  encoded(out / "glb", "tet.glb", tet, io::Format::Glb);
  encoded(out / "glb", "attr.glb", tet_attr, io::Format::Glb);
  encoded(out / "draco_stream", "tet.pdrc", tet, io::Format::DracoStream);
  // Several chunks, so the record sequence and the trailer's offsets are seeded.
  std::string multi;
  io::DracoStreamWriter w;
  io::DracoStreamOptions o;
  o.bounds = compute_bounds(g.positions);
  Status s = w.open_memory(&multi, o);
  if (s) s = io::write_draco_stream(g, w, 4);
  if (s) s = w.finish();
  if (!s) {
    std::fprintf(stderr, "make_seeds: grid.pdrc: %s\n", s.message().c_str());
    ++g_failures;
  } else {
    write(out / "draco_stream", "grid_chunks.pdrc", multi);
  }
}

std::string gzip(std::string_view data) {
  z_stream z{};
  deflateInit2(&z, 9, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY);
  std::string out(deflateBound(&z, uLong(data.size())) + 64, '\0');
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
  z.avail_in = uInt(data.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = uInt(out.size());
  deflate(&z, Z_FINISH);
  out.resize(z.total_out);
  deflateEnd(&z);
  return out;
}

template <typename T>
void put(std::string& s, std::size_t off, T v, bool big = false) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  if (big != (std::endian::native == std::endian::big))
    for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
  std::memcpy(s.data() + off, b, sizeof(T));
}

// A 3x2x2 NIfTI-1 single file (offsets from nifti1.h); `form` 0 pixdim, 1 qform, 2 sform.
std::string nifti(bool big, std::int16_t datatype, std::int16_t bitpix, int form, int dims4 = 3) {
  std::string h(352, '\0');
  put<std::int32_t>(h, 0, 348, big);
  const std::int16_t dim[8] = {std::int16_t(dims4), 3, 2, 2, 2, 1, 1, 1};
  for (int i = 0; i < 8; ++i) put<std::int16_t>(h, 40 + 2 * std::size_t(i), dim[i], big);
  put<std::int16_t>(h, 70, datatype, big);
  put<std::int16_t>(h, 72, bitpix, big);
  const float pix[4] = {1, 0.5f, 0.75f, 2};
  for (int i = 0; i < 4; ++i) put<float>(h, 76 + 4 * std::size_t(i), pix[i], big);
  put<float>(h, 108, 352.0f, big);
  put<float>(h, 112, 2.0f, big);   // scl_slope
  put<float>(h, 116, -1.0f, big);  // scl_inter
  h[123] = 2;                      // xyzt_units: mm
  if (form == 1) {
    put<std::int16_t>(h, 252, 1, big);
    put<float>(h, 256, 0.0f, big);
    put<float>(h, 260, 0.0f, big);
    put<float>(h, 264, 1.0f, big);
    put<float>(h, 268, 10.0f, big);
  } else if (form == 2) {
    put<std::int16_t>(h, 254, 1, big);
    const float srow[12] = {-0.5f, 0, 0, 90, 0, 0.75f, 0, -126, 0, 0, 2, -72};
    for (int i = 0; i < 12; ++i) put<float>(h, 280 + 4 * std::size_t(i), srow[i], big);
  }
  std::memcpy(h.data() + 344, "n+1\0", 4);
  const std::size_t voxels = 3 * 2 * 2 * std::size_t(dims4 == 4 ? 2 : 1);
  for (std::size_t i = 0; i < voxels * std::size_t(bitpix / 8); ++i) h.push_back(char(i * 37 + 1));
  return h;
}

std::string nrrd(std::string_view type, std::string_view encoding, std::string_view extra, std::string_view data) {
  std::string s = "NRRD0004\n# a comment\ntype: " + std::string(type) +
                  "\ndimension: 3\nsizes: 3 2 2\nencoding: " + std::string(encoding) + "\n" + std::string(extra) + "\n";
  return s + std::string(data);
}

void volume_seeds(const fs::path& out) {
  const fs::path n = out / "nifti";
  write(n, "u8_pixdim.nii", nifti(false, 2, 8, 0));
  write(n, "i16_qform.nii", nifti(false, 4, 16, 1));
  write(n, "f32_sform_be.nii", nifti(true, 16, 32, 2));
  write(n, "f64_4d.nii", nifti(false, 64, 64, 2, 4));
  write(n, "u16_sform.nii.gz", gzip(nifti(false, 512, 16, 2)));
  const fs::path r = out / "nrrd";
  std::string raw12(12, '\0');
  for (int i = 0; i < 12; ++i) raw12[std::size_t(i)] = char(i * 20);
  write(
      r, "u8_raw.nrrd",
      nrrd("uint8", "raw",
           "space: left-posterior-superior\nspace directions: (1,0,0) (0,1,0) (0,0,2)\nspace origin: (0,0,0)", raw12));
  std::string s16(24, '\0');
  for (int i = 0; i < 24; ++i) s16[std::size_t(i)] = char(i * 7);
  write(r, "short_big_spacings.nrrd", nrrd("short", "raw", "endian: big\nspacings: 1 1 1.5\nbyte skip: 0", s16));
  write(r, "float_ascii.nrrd",
        nrrd("float", "ascii", "space: RAS\nspace directions: (1,0,0) (0,1,0) (0,0,1)",
             "0 1 2 3 4 5\n6 7 8 9 10 11.5\n"));
  write(r, "u8_gzip.nrrd", nrrd("unsigned char", "gzip", "spacings: 1 1 1", gzip(raw12)));
}

void job_option_seeds(const fs::path& out) {
  const fs::path j = out / "job_options";
  write(j, "ratio.txt", "90s\nratio=8.5");
  write(j, "target.txt", "15m\ntarget-triangles=1000\nquality=4\ndistance-to-plane=0.2\nrelative=true");
  write(j, "flags.txt", "forever\nno-normal-criterion=1\nfeature-angle=60\naspect-ratio=40\niterations=3");
  write(j, "memory.txt", "0\nmemory=64M\nchunk-triangles=1000\nthreads=1\nmax-error=0.5\ninitial-error=0.01");
  // Bodies of POST /jobs, and upload queries (a leading '?').
  const fs::path r = out / "job_request";
  write(r, "full.json",
        R"({"input": "/data/skull.ply", "format": "drc", "options": {"ratio": 8.5, "relative": true}})");
  write(r, "minimal.json", R"({"input": "/a.stl"})");
  write(r, "options.json",
        R"({"input": "/a.obj", "options": {"target-triangles": 1000, "quality": "4", "memory": "64M", "threads": 1}})");
  write(r, "escapes.json", R"({"input": "/d\u00e9j\u00e0/a b.ply", "format": "glb", "options": {}})");
  write(r, "upload.txt", "?ratio=4&input_format=obj&format=pdrc");
  // Whole requests (fuzz_job_request answers them through the daemon's routes; its token is "fuzz").
  const std::string auth = "Host: 127.0.0.1\r\nAuthorization: Bearer fuzz\r\n";
  write(r, "http_health.txt", "GET /health HTTP/1.1\r\n" + auth + "\r\n");
  write(r, "http_status.txt", "GET /jobs/0123456789abcdef HTTP/1.1\r\n" + auth + "\r\n");
  write(r, "http_submit.txt",
        "POST /jobs HTTP/1.1\r\n" + auth +
            "Content-Type: application/json\r\nContent-Length: 19\r\n\r\n{\"input\": \"/a.ply\"}");
  write(r, "http_upload.txt",
        "POST /jobs?ratio=2 HTTP/1.1\r\n" + auth +
            "Content-Type: application/octet-stream\r\nContent-Length: 9\r\n\r\nsolid x\n\n");
  write(r, "http_delete.txt", "DELETE /jobs/%2e%2e HTTP/1.1\r\n" + auth + "\r\n");
  // CI's finding: a request line of a method alone, answered 400 without a body (it is HEAD).
  write(r, "http_head_alone.txt", "HEAD\r\n\r\n");
}

// One DICOM Part 10 slice drawn element by element (PS3.10 meta group, then
// the dataset in explicit or implicit VR little endian): a 4 x 3 int16 CT slice at z.
std::string dicom_slice(double z, bool implicit_vr, const std::string& series = "1.2.3.4") {
  auto el = [](std::string& out, std::uint16_t g, std::uint16_t e, const char* vr, std::string value, bool expl) {
    if (value.size() % 2) value.push_back(std::string_view(vr) == "UI" ? '\0' : ' ');
    auto u16 = [&](std::uint16_t v) { out.push_back(char(v & 0xff)), out.push_back(char(v >> 8)); };
    auto u32 = [&](std::uint32_t v) { u16(std::uint16_t(v & 0xffff)), u16(std::uint16_t(v >> 16)); };
    u16(g), u16(e);
    const std::string_view v(vr);
    if (expl) {
      out.append(vr, 2);
      if (v == "OB" || v == "OW" || v == "SQ" || v == "UN" || v == "UT") u16(0), u32(std::uint32_t(value.size()));
      else u16(std::uint16_t(value.size()));
    } else {
      u32(std::uint32_t(value.size()));
    }
    out += value;
  };
  auto us = [](std::uint16_t v) { return std::string{char(v & 0xff), char(v >> 8)}; };
  std::string meta;
  const std::string ts = implicit_vr ? "1.2.840.10008.1.2" : "1.2.840.10008.1.2.1";
  el(meta, 0x0002, 0x0001, "OB", std::string("\0\1", 2), true);
  el(meta, 0x0002, 0x0002, "UI", "1.2.840.10008.5.1.4.1.1.2", true);
  el(meta, 0x0002, 0x0003, "UI", "1.2.3.4.5." + std::to_string(int(z * 10)), true);
  el(meta, 0x0002, 0x0010, "UI", ts, true);
  std::string out(128, '\0');
  out += "DICM";
  el(out, 0x0002, 0x0000, "UL", std::string{char(meta.size() & 0xff), char(meta.size() >> 8 & 0xff), 0, 0}, true);
  out += meta;
  const bool x = !implicit_vr;
  char pos[64];
  std::snprintf(pos, sizeof pos, "-10\\20.5\\%g", z);
  el(out, 0x0008, 0x0016, "UI", "1.2.840.10008.5.1.4.1.1.2", x);
  el(out, 0x0008, 0x0060, "CS", "CT", x);
  el(out, 0x0020, 0x000e, "UI", series, x);
  el(out, 0x0020, 0x0032, "DS", pos, x);
  el(out, 0x0020, 0x0037, "DS", "1\\0\\0\\0\\1\\0", x);
  el(out, 0x0028, 0x0002, "US", us(1), x);
  el(out, 0x0028, 0x0004, "CS", "MONOCHROME2", x);
  el(out, 0x0028, 0x0010, "US", us(3), x);
  el(out, 0x0028, 0x0011, "US", us(4), x);
  el(out, 0x0028, 0x0030, "DS", "0.5\\0.7", x);
  el(out, 0x0028, 0x0100, "US", us(16), x);
  el(out, 0x0028, 0x0101, "US", us(12), x);
  el(out, 0x0028, 0x0102, "US", us(11), x);
  el(out, 0x0028, 0x0103, "US", us(1), x);
  el(out, 0x0028, 0x1052, "DS", "-1024", x);
  el(out, 0x0028, 0x1053, "DS", "1", x);
  std::string pixels;
  for (int n = 0; n < 12; ++n) pixels += us(std::uint16_t(n * 300 + int(z)));
  el(out, 0x7fe0, 0x0010, "OW", pixels, x);
  return out;
}

void dicom_seeds(const fs::path& out) {
  const fs::path d = out / "dicom";
  const std::string cut = "PARE-SLICE";
  write(d, "one_slice.dcm", dicom_slice(0, false));
  write(d, "three_slices.dcm", dicom_slice(2, false) + cut + dicom_slice(0, false) + cut + dicom_slice(1, false));
  write(d, "implicit_two.dcm", dicom_slice(0, true) + cut + dicom_slice(1.5, true));
  write(d, "two_series.dcm", dicom_slice(0, false) + cut + dicom_slice(1, false) + cut + dicom_slice(0, false, "9.9"));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_seeds OUT_DIR\n");
    return 2;
  }
  const fs::path out = argv[1];
  mesh_seeds(out);
  volume_seeds(out);
  dicom_seeds(out);
  job_option_seeds(out);
  return g_failures == 0 ? 0 : 1;
}
