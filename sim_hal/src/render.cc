#include "aclm/sim_hal/render.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <vector>

#ifdef ACLM_HAVE_OSMESA
#include <GL/osmesa.h>
#endif
#ifdef ACLM_HAVE_ZLIB
#include <zlib.h>
#endif

namespace aclm::sim_hal {
namespace {

std::uint32_t Crc32(const unsigned char* p, size_t n, std::uint32_t crc = 0) {
  static std::uint32_t table[256];
  static bool init = false;
  if (!init) {
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      table[i] = c;
    }
    init = true;
  }
  crc = ~crc;
  for (size_t i = 0; i < n; ++i) crc = table[(crc ^ p[i]) & 0xFF] ^ (crc >> 8);
  return ~crc;
}

void Put32(std::vector<unsigned char>* v, std::uint32_t x) {
  v->push_back(static_cast<unsigned char>(x >> 24));
  v->push_back(static_cast<unsigned char>(x >> 16));
  v->push_back(static_cast<unsigned char>(x >> 8));
  v->push_back(static_cast<unsigned char>(x));
}

void Chunk(std::vector<unsigned char>* out, const char* type, const std::vector<unsigned char>& data) {
  Put32(out, static_cast<std::uint32_t>(data.size()));
  std::vector<unsigned char> td(type, type + 4);
  td.insert(td.end(), data.begin(), data.end());
  out->insert(out->end(), td.begin(), td.end());
  Put32(out, Crc32(td.data(), td.size()));
}

std::vector<unsigned char> Deflate(const std::vector<unsigned char>& raw) {
#ifdef ACLM_HAVE_ZLIB
  uLongf n = compressBound(static_cast<uLong>(raw.size()));
  std::vector<unsigned char> packed(n);
  if (compress2(packed.data(), &n, raw.data(), static_cast<uLong>(raw.size()), 6) == Z_OK) {
    packed.resize(n);
    return packed;
  }
#endif
  // zlib stream of stored (uncompressed) blocks.
  std::vector<unsigned char> z = {0x78, 0x01};
  size_t pos = 0;
  do {
    const size_t len = std::min<size_t>(65535, raw.size() - pos);
    const bool last = pos + len == raw.size();
    z.push_back(last ? 1 : 0);
    z.push_back(static_cast<unsigned char>(len & 0xFF));
    z.push_back(static_cast<unsigned char>(len >> 8));
    z.push_back(static_cast<unsigned char>(~len & 0xFF));
    z.push_back(static_cast<unsigned char>((~len >> 8) & 0xFF));
    z.insert(z.end(), raw.begin() + static_cast<long>(pos), raw.begin() + static_cast<long>(pos + len));
    pos += len;
  } while (pos < raw.size());
  std::uint32_t a = 1, b = 0;
  for (unsigned char c : raw) {
    a = (a + c) % 65521;
    b = (b + a) % 65521;
  }
  Put32(&z, (b << 16) | a);
  return z;
}

}  // namespace

bool WritePng(const std::string& path, const unsigned char* rgb, int width, int height,
              std::string* error) {
  std::vector<unsigned char> raw;
  raw.reserve(static_cast<size_t>(height) * (3 * static_cast<size_t>(width) + 1));
  for (int y = 0; y < height; ++y) {
    raw.push_back(0);  // filter: none
    const unsigned char* row = rgb + static_cast<size_t>(y) * 3 * static_cast<size_t>(width);
    raw.insert(raw.end(), row, row + 3 * width);
  }
  std::vector<unsigned char> png = {0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A};
  std::vector<unsigned char> ihdr;
  Put32(&ihdr, static_cast<std::uint32_t>(width));
  Put32(&ihdr, static_cast<std::uint32_t>(height));
  ihdr.insert(ihdr.end(), {8, 2, 0, 0, 0});  // 8-bit RGB, deflate, no filter, no interlace
  Chunk(&png, "IHDR", ihdr);
  Chunk(&png, "IDAT", Deflate(raw));
  Chunk(&png, "IEND", {});
  FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) {
    *error = "cannot write '" + path + "'";
    return false;
  }
  const bool ok = std::fwrite(png.data(), 1, png.size(), f) == png.size();
  std::fclose(f);
  if (!ok) *error = "short write to '" + path + "'";
  return ok;
}

bool OffscreenRenderingAvailable() noexcept {
#ifdef ACLM_HAVE_OSMESA
  return true;
#else
  return false;
#endif
}

bool RenderToPng(const mjModel* m, mjData* d, const RenderOptions& opt, const std::string& path,
                 std::string* error) {
#ifndef ACLM_HAVE_OSMESA
  (void)m;
  (void)d;
  (void)opt;
  (void)path;
  *error = "offscreen rendering: this build has no OSMesa (install libosmesa6-dev and reconfigure)";
  return false;
#else
  const int w = std::min(opt.width, m->vis.global.offwidth);
  const int h = std::min(opt.height, m->vis.global.offheight);
  OSMesaContext ctx = OSMesaCreateContextExt(OSMESA_RGBA, 24, 8, 0, nullptr);
  if (ctx == nullptr) {
    *error = "OSMesaCreateContextExt failed";
    return false;
  }
  std::vector<unsigned char> buffer(static_cast<size_t>(w) * static_cast<size_t>(h) * 4);
  if (!OSMesaMakeCurrent(ctx, buffer.data(), GL_UNSIGNED_BYTE, w, h)) {
    OSMesaDestroyContext(ctx);
    *error = "OSMesaMakeCurrent failed";
    return false;
  }
  mj_forward(m, d);
  mjvScene scn;
  mjvCamera cam;
  mjvOption vopt;
  mjrContext con;
  mjv_defaultScene(&scn);
  mjv_defaultCamera(&cam);
  mjv_defaultOption(&vopt);
  mjr_defaultContext(&con);
  mjv_makeScene(m, &scn, 4000);
  mjr_makeContext(m, &con, mjFONTSCALE_100);
  mjr_setBuffer(mjFB_OFFSCREEN, &con);
  cam.type = mjCAMERA_FREE;
  cam.azimuth = opt.azimuth;
  cam.elevation = opt.elevation;
  for (int k = 0; k < 3; ++k) cam.lookat[k] = opt.lookat[k];
  double extent = 1.0;
  if (opt.auto_lookat) {
    // Mean and spread of the bodies that have a free joint (robots' trunks, payload).
    double c[3] = {0, 0, 0};
    int n = 0;
    for (int j = 0; j < m->njnt; ++j) {
      if (m->jnt_type[j] != mjJNT_FREE) continue;
      const int b = m->jnt_bodyid[j];
      for (int k = 0; k < 3; ++k) c[k] += d->xpos[3 * b + k];
      ++n;
    }
    if (n > 0) {
      for (int k = 0; k < 3; ++k) cam.lookat[k] = c[k] / n;
      for (int j = 0; j < m->njnt; ++j) {
        if (m->jnt_type[j] != mjJNT_FREE) continue;
        const int b = m->jnt_bodyid[j];
        extent = std::max(extent, std::hypot(d->xpos[3 * b] - cam.lookat[0],
                                             d->xpos[3 * b + 1] - cam.lookat[1]) + 0.8);
      }
    }
  }
  cam.distance = opt.distance > 0 ? opt.distance : 2.2 * extent + 1.0;
  mjv_updateScene(m, d, &vopt, nullptr, &cam, mjCAT_ALL, &scn);
  const mjrRect viewport = {0, 0, w, h};
  mjr_render(viewport, &scn, &con);
  std::vector<unsigned char> rgb(static_cast<size_t>(w) * static_cast<size_t>(h) * 3);
  mjr_readPixels(rgb.data(), nullptr, viewport, &con);
  mjr_freeContext(&con);
  mjv_freeScene(&scn);
  OSMesaDestroyContext(ctx);
  // OpenGL rows run bottom to top; PNG's top to bottom.
  std::vector<unsigned char> flipped(rgb.size());
  const size_t row = 3 * static_cast<size_t>(w);
  for (int y = 0; y < h; ++y) {
    std::copy_n(rgb.data() + static_cast<size_t>(h - 1 - y) * row, row,
                flipped.data() + static_cast<size_t>(y) * row);
  }
  return WritePng(path, flipped.data(), w, h, error);
#endif
}

}  // namespace aclm::sim_hal
