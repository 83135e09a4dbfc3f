// Offscreen rendering (OSMesa) of the two-robot scene to PNG.
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "aclm/sim_hal/render.h"
#include "aclm/sim_hal/sim_world.h"

#if defined(__SANITIZE_ADDRESS__)
// Mesa's OSMesa keeps ~480 bytes of one-time global state that it never frees (seen with
// LeakSanitizer on Debian 12's libOSMesa.so.8); not ours to fix, so suppress only that
// library's leaks in this binary.
extern "C" const char* __lsan_default_suppressions() { return "leak:libOSMesa.so\n"; }
#endif

namespace aclm::sim_hal {
namespace {

TEST(Render, WritesAPngOfTheTwoRobotScene) {
  if (!OffscreenRenderingAvailable()) GTEST_SKIP() << "built without OSMesa";
  SceneSpec spec;
  ASSERT_TRUE(MakeBuiltinScene("two-robots-flat-box", &spec));
  std::string error;
  std::unique_ptr<SimWorld> w = SimWorld::Create(spec, {}, &error);
  ASSERT_NE(w, nullptr) << error;
  const char* bin = std::getenv("ACLM_BINARY_DIR");
  const std::string path = std::string(bin ? bin : ".") + "/sim_render_test.png";
  RenderOptions opt;
  opt.width = 320;
  opt.height = 240;
  ASSERT_TRUE(RenderToPng(w->model(), w->data(), opt, path, &error)) << error;
  FILE* f = std::fopen(path.c_str(), "rb");
  ASSERT_NE(f, nullptr);
  std::vector<unsigned char> head(24);
  ASSERT_EQ(std::fread(head.data(), 1, head.size(), f), head.size());
  std::fseek(f, 0, SEEK_END);
  const long size = std::ftell(f);
  std::fclose(f);
  EXPECT_EQ(head[1], 'P');
  EXPECT_EQ(head[2], 'N');
  EXPECT_EQ(head[3], 'G');
  // IHDR width/height.
  EXPECT_EQ((head[16] << 24) | (head[17] << 16) | (head[18] << 8) | head[19], 320);
  EXPECT_EQ((head[20] << 24) | (head[21] << 16) | (head[22] << 8) | head[23], 240);
  EXPECT_GT(size, 2000);  // not a blank frame (a uniform image compresses to < 1 kB)
}

TEST(Render, PngWriterRejectsAnUnwritablePath) {
  const unsigned char px[3] = {1, 2, 3};
  std::string error;
  EXPECT_FALSE(WritePng("no/such/dir/x.png", px, 1, 1, &error));
  EXPECT_NE(error.find("no/such/dir/x.png"), std::string::npos);
}

}  // namespace
}  // namespace aclm::sim_hal
