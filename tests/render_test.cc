#include "render/render.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <zlib.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>

#include "core/error.h"
#include "experiment/spec.h"
#include "plant/plant.h"
#include "test_util.h"

namespace ortholab {
namespace {

// A body on a slide joint along x, pulled by gravity along the slide so it
// moves between frames, with a light, a floor and a named camera.
constexpr const char* kSpringXml = R"(
<mujoco model="render_spring">
  <option timestep="0.002" gravity="20 0 0"/>
  <worldbody>
    <light name="top" pos="0 0 2" dir="0 0 -1" diffuse="1 1 1"/>
    <geom name="floor" type="plane" size="1 1 0.01" pos="0 0 -0.2"
          rgba="0.2 0.6 0.2 1"/>
    <camera name="side" pos="0 -1.5 0.3" xyaxes="1 0 0 0 0.2 1"/>
    <body name="mass">
      <joint name="x" type="slide" axis="1 0 0" stiffness="5"/>
      <geom name="ball" type="sphere" size="0.1" mass="1" rgba="0.9 0.2 0.2 1"/>
    </body>
  </worldbody>
</mujoco>
)";

// Makes a renderer, or skips the test (with the reason) when this machine
// has no working OSMesa: a skip, never a silent pass.
#define MAKE_RENDERER_OR_SKIP(var, ...)                     \
  std::unique_ptr<OffscreenRenderer> var;                   \
  try {                                                     \
    var = std::make_unique<OffscreenRenderer>(__VA_ARGS__); \
  } catch (const NoGlBackendError& e) {                     \
    GTEST_SKIP() << e.what();                               \
  }

double Variance(const std::vector<unsigned char>& img) {
  double mean = 0.0;
  for (unsigned char c : img) mean += c;
  mean /= img.size();
  double var = 0.0;
  for (unsigned char c : img) var += (c - mean) * (c - mean);
  return var / img.size();
}

size_t DistinctColors(const std::vector<unsigned char>& img) {
  std::set<uint32_t> colors;
  for (size_t i = 0; i + 2 < img.size(); i += 3) {
    colors.insert(img[i] << 16 | img[i + 1] << 8 | img[i + 2]);
  }
  return colors.size();
}

long AbsDiff(const std::vector<unsigned char>& a,
             const std::vector<unsigned char>& b) {
  long sum = 0;
  for (size_t i = 0; i < a.size(); ++i) sum += std::abs(a[i] - b[i]);
  return sum;
}

uint32_t BigEndian32(const unsigned char* p) {
  return uint32_t{p[0]} << 24 | uint32_t{p[1]} << 16 | uint32_t{p[2]} << 8 |
         uint32_t{p[3]};
}

// A decoded 8-bit RGB PNG: rgb is width*height*3 bytes, rows top to bottom.
struct Png {
  int width = 0, height = 0;
  std::vector<unsigned char> rgb;
};

// Decodes the PNG file at `path` as the frame sink writes it: checks the
// signature, IHDR (bit depth 8, colour type 2, no interlace), every chunk's
// CRC-32, concatenates the IDAT chunks, inflates them and undoes the row
// filters (all five types). Returns "" or what is wrong.
std::string DecodePng(const std::string& path, Png* png) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return "cannot open " + path;
  const std::string file((std::istreambuf_iterator<char>(f)),
                         std::istreambuf_iterator<char>());
  const auto* b = reinterpret_cast<const unsigned char*>(file.data());
  const unsigned char kSignature[8] = {0x89, 'P',  'N',  'G',
                                       '\r', '\n', 0x1a, '\n'};
  if (file.size() < 8 || std::memcmp(b, kSignature, 8) != 0) {
    return "no PNG signature";
  }
  std::vector<unsigned char> idat;
  bool ihdr = false, iend = false;
  size_t at = 8;
  while (!iend) {
    if (at + 12 > file.size())
      return "truncated chunk at " + std::to_string(at);
    const uint32_t length = BigEndian32(b + at);
    if (at + 12 + length > file.size()) return "truncated chunk data";
    const std::string type(file, at + 4, 4);
    const unsigned char* data = b + at + 8;
    const uLong crc = crc32(crc32(0L, Z_NULL, 0), b + at + 4, length + 4);
    if (BigEndian32(data + length) != crc) return "bad CRC in " + type;
    if (!ihdr && type != "IHDR") return "first chunk is " + type;
    if (type == "IHDR") {
      if (ihdr || length != 13) return "bad IHDR";
      ihdr = true;
      png->width = static_cast<int>(BigEndian32(data));
      png->height = static_cast<int>(BigEndian32(data + 4));
      if (data[8] != 8) return "bit depth " + std::to_string(data[8]);
      if (data[9] != 2) return "colour type " + std::to_string(data[9]);
      if (data[10] != 0 || data[11] != 0 || data[12] != 0) {
        return "unexpected compression/filter/interlace method";
      }
    } else if (type == "IDAT") {
      idat.insert(idat.end(), data, data + length);
    } else if (type == "IEND") {
      iend = true;
    }
    at += 12 + length;
  }
  if (at != file.size()) return "bytes after IEND";
  const size_t stride = static_cast<size_t>(png->width) * 3;
  std::vector<unsigned char> raw((stride + 1) * png->height);
  uLongf raw_size = raw.size();
  if (uncompress(raw.data(), &raw_size, idat.data(), idat.size()) != Z_OK ||
      raw_size != raw.size()) {
    return "IDAT does not inflate to " + std::to_string(raw.size()) + " bytes";
  }
  png->rgb.assign(stride * png->height, 0);
  for (int y = 0; y < png->height; ++y) {
    const unsigned char filter = raw[y * (stride + 1)];
    const unsigned char* in = raw.data() + y * (stride + 1) + 1;
    unsigned char* out = png->rgb.data() + y * stride;
    const unsigned char* up = y > 0 ? out - stride : nullptr;
    for (size_t i = 0; i < stride; ++i) {
      const int a = i >= 3 ? out[i - 3] : 0, c = up && i >= 3 ? up[i - 3] : 0;
      const int u = up ? up[i] : 0;
      int predictor = 0;
      switch (filter) {
        case 0:
          break;
        case 1:
          predictor = a;
          break;
        case 2:
          predictor = u;
          break;
        case 3:
          predictor = (a + u) / 2;
          break;
        case 4: {
          const int p = a + u - c, pa = std::abs(p - a), pb = std::abs(p - u),
                    pc = std::abs(p - c);
          predictor = pa <= pb && pa <= pc ? a : pb <= pc ? u : c;
          break;
        }
        default:
          return "row " + std::to_string(y) + ": filter " +
                 std::to_string(filter);
      }
      out[i] = static_cast<unsigned char>(in[i] + predictor);
    }
  }
  return "";
}

TEST(RenderTest, FramesAreNotBlankAndFollowTheMotion) {
  ModelPtr m = LoadModelFromString(kSpringXml);
  DataPtr d(mj_makeData(m.get()));
  mj_forward(m.get(), d.get());
  // Larger than the model's default 640x480 offscreen buffer.
  MAKE_RENDERER_OR_SKIP(renderer, m.get(), 800, 600);
  std::vector<std::vector<unsigned char>> frames;
  for (int f = 0; f < 3; ++f) {
    frames.push_back(renderer->Render(d.get(), "t (s)", "0"));
    for (int k = 0; k < 50; ++k) mj_step(m.get(), d.get());
  }
  ASSERT_GT(d->qpos[0], 0.05);  // the body did move
  for (const auto& img : frames) {
    EXPECT_EQ(img.size(), 800u * 600u * 3u);
    EXPECT_GT(Variance(img), 0.0);
    EXPECT_GT(DistinctColors(img), 1u);
  }
  EXPECT_GT(AbsDiff(frames[0], frames[1]), 0);
  EXPECT_GT(AbsDiff(frames[1], frames[2]), 0);
}

TEST(RenderTest, NamedCameraRendersAndSizeMatches) {
  ModelPtr m = LoadModelFromString(kSpringXml);
  DataPtr d(mj_makeData(m.get()));
  mj_forward(m.get(), d.get());
  MAKE_RENDERER_OR_SKIP(renderer, m.get(), 320, 240, "side");
  EXPECT_EQ(renderer->width(), 320);
  EXPECT_EQ(renderer->height(), 240);
  const std::vector<unsigned char> a = renderer->Render(d.get());
  EXPECT_EQ(a.size(), 320u * 240u * 3u);
  EXPECT_GT(Variance(a), 0.0);
  for (int k = 0; k < 100; ++k) mj_step(m.get(), d.get());
  EXPECT_GT(AbsDiff(a, renderer->Render(d.get())), 0);
}

TEST(RenderTest, BadCameraNameIsAnInputErrorListingCameras) {
  ModelPtr m = LoadModelFromString(kSpringXml);
  EXPECT_EQ(FindCamera(m.get(), ""), -1);
  EXPECT_EQ(FindCamera(m.get(), "side"), 0);
  try {
    OffscreenRenderer r(m.get(), 64, 48, "nope");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "--camera");
    EXPECT_NE(e.message().find("side"), std::string::npos) << e.what();
  }
}

TEST(RenderTest, BadSizeIsAnInputError) {
  ModelPtr m = LoadModelFromString(kSpringXml);
  EXPECT_THROW(OffscreenRenderer(m.get(), 0, 48), InputError);
  EXPECT_THROW(MakeVideoSink("/tmp/x.mp4", 63, 48, 30.0), InputError);
}

TEST(RenderTest, ExperimentWritesPngFrames) {
  testing::TempDir tmp;
  ExperimentSpec spec =
      LoadExperiment(std::string(ORTHOLAB_TEST_SOURCE_DIR) +
                         "/experiments/spring_1dof_impedance.json",
                     {"duration=0.2"});
  ModelPtr model = LoadExperimentModel(spec);
  RenderOptions o;
  o.frames_dir = tmp.File("frames");
  o.fps = 20;  // every 50 steps of 1 ms
  o.width = 160;
  o.height = 120;
  RenderResult r;
  try {
    r = RenderExperiment(spec, model.get(), o);
  } catch (const NoGlBackendError& e) {
    GTEST_SKIP() << e.what();
  }
  EXPECT_EQ(r.status, RunStatus::kOk) << r.message;
  EXPECT_EQ(r.steps, 200);
  EXPECT_EQ(r.frames, 4);
  EXPECT_DOUBLE_EQ(r.frame_fps, 20.0);
  Png png;
  ASSERT_EQ(DecodePng(tmp.File("frames/frame_00003.png"), &png), "");
  EXPECT_EQ(png.width, 160);
  EXPECT_EQ(png.height, 120);
  EXPECT_EQ(png.rgb.size(), 160u * 120u * 3u);
  EXPECT_GT(Variance(png.rgb), 0.0);
  EXPECT_FALSE(std::filesystem::exists(tmp.File("frames/frame_00004.png")));
  // Only the four frames: no temporary files left behind.
  size_t files = 0;
  for (const auto& e :
       std::filesystem::directory_iterator(tmp.File("frames"))) {
    EXPECT_EQ(e.path().extension(), ".png") << e.path();
    ++files;
  }
  EXPECT_EQ(files, 4u);

  o.camera = "missing";
  EXPECT_THROW(RenderExperiment(spec, model.get(), o), InputError);
}

// The sink's PNG holds exactly the pixels written (a 3x2 image exercising
// the Sub filter's wrap-around), is written atomically (no temporary file
// left, failures name the path) and ffmpeg reads it.
TEST(RenderTest, PngSinkRoundTripsAndFfmpegReadsIt) {
  testing::TempDir tmp;
  const std::vector<unsigned char> image = {
      255, 0,   0,  0, 255, 0, 0,   0,   255,  // red green blue
      10,  200, 30, 0, 0,   0, 255, 255, 255,  // olive black white
  };
  std::unique_ptr<FrameSink> sink = MakePngSink(tmp.File("frames"), 3, 2);
  sink->Write(image);
  std::vector<unsigned char> second = image;
  std::reverse(second.begin(), second.end());
  sink->Write(second);
  Png png;
  ASSERT_EQ(DecodePng(tmp.File("frames/frame_00000.png"), &png), "");
  EXPECT_EQ(png.width, 3);
  EXPECT_EQ(png.height, 2);
  EXPECT_EQ(png.rgb, image);
  ASSERT_EQ(DecodePng(tmp.File("frames/frame_00001.png"), &png), "");
  EXPECT_EQ(png.rgb, second);
  EXPECT_THROW(sink->Write({1, 2, 3}), std::runtime_error);  // wrong size
  // frame_00002.png cannot be made: a folder is in the way.
  std::filesystem::create_directories(tmp.File("frames/frame_00002.png/x"));
  try {
    sink->Write(image);
    FAIL() << "expected std::runtime_error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(tmp.File("frames/frame_00002.png")),
              std::string::npos)
        << e.what();
  }
  sink->Close();
  std::set<std::string> names;
  for (const auto& e :
       std::filesystem::directory_iterator(tmp.File("frames"))) {
    names.insert(e.path().filename().string());
  }
  EXPECT_EQ(names, (std::set<std::string>{"frame_00000.png", "frame_00001.png",
                                          "frame_00002.png"}));
  EXPECT_THROW(MakePngSink(tmp.Write("file", "x") + "/frames", 3, 2),
               std::runtime_error);

  if (std::system("command -v ffmpeg >/dev/null 2>&1") != 0) {
    GTEST_SKIP() << "ffmpeg not on PATH";
  }
  const std::string frame = tmp.File("frames/frame_00000.png");
  EXPECT_EQ(
      std::system(("ffmpeg -v error -i '" + frame + "' -f null -").c_str()), 0);
  // ffmpeg decodes the same pixels.
  const std::string raw = tmp.File("frame.rgb");
  ASSERT_EQ(std::system(("ffmpeg -v error -i '" + frame +
                         "' -f rawvideo -pix_fmt rgb24 '" + raw + "'")
                            .c_str()),
            0);
  std::ifstream f(raw, std::ios::binary);
  const std::vector<unsigned char> decoded((std::istreambuf_iterator<char>(f)),
                                           std::istreambuf_iterator<char>());
  EXPECT_EQ(decoded, image);
}

// Frames go through exclusive temporaries: symlinks planted at the names
// frames' temporaries used to have (.frame_NNNNN.png.tmp<pid>) and at the
// frames themselves never lead a write elsewhere; frames are mode 0644.
TEST(RenderTest, PngSinkNeverFollowsAPlantedSymlink) {
  testing::TempDir tmp;
  const std::string victim = tmp.Write("victim", "precious");
  std::filesystem::create_directories(tmp.File("frames"));
  for (int i = 0; i < 4; ++i) {
    char name[64];
    std::snprintf(name, sizeof name, "frames/.frame_%05d.png.tmp%d", i,
                  static_cast<int>(getpid()));
    std::filesystem::create_symlink(victim, tmp.File(name));
  }
  std::filesystem::create_symlink(victim, tmp.File("frames/frame_00001.png"));
  const mode_t old = umask(077);
  std::unique_ptr<FrameSink> sink = MakePngSink(tmp.File("frames"), 1, 1);
  for (int i = 0; i < 4; ++i) sink->Write({1, 2, 3});
  sink->Close();
  umask(old);
  EXPECT_EQ(testing::ReadAll(victim), "precious");
  for (int i = 0; i < 4; ++i) {
    char name[64];
    std::snprintf(name, sizeof name, "frames/frame_%05d.png", i);
    EXPECT_FALSE(std::filesystem::is_symlink(tmp.File(name))) << name;
    struct stat st;
    ASSERT_EQ(stat(tmp.File(name).c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 07777, 0644u) << name;
    Png png;
    EXPECT_EQ(DecodePng(tmp.File(name), &png), "") << name;
  }
}

TEST(RenderTest, PngSinkRemovesThePreviousRendersFramesOnly) {
  // A longer render left frames 0..3; this one writes one. Only names the
  // sink writes go (a planted symlink as a link, its target kept).
  testing::TempDir tmp;
  const std::string victim = tmp.Write("victim", "precious");
  for (const char* f : {"frame_00000.png", "frame_00001.png", "frame_00003.png",
                        "frame_123456.png"}) {
    tmp.Write(std::string("frames/") + f, "old frame");
  }
  std::filesystem::create_symlink(victim, tmp.File("frames/frame_00002.png"));
  const std::vector<std::string> kept = {
      "notes.txt",       "frame_1.png",     "frame_00004.png.bak",
      "frame_0000x.png", "Frame_00005.png", "frame_00006.PNG"};
  for (const std::string& f : kept) tmp.Write("frames/" + f, "mine");
  std::filesystem::create_directories(tmp.File("frames/frame_00007.png"));
  std::unique_ptr<FrameSink> sink = MakePngSink(tmp.File("frames"), 1, 1);
  sink->Write({1, 2, 3});
  sink->Close();
  std::set<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(tmp.File("frames")))
    names.insert(e.path().filename().string());
  std::set<std::string> expected(kept.begin(), kept.end());
  expected.insert({"frame_00000.png", "frame_00007.png"});
  EXPECT_EQ(names, expected);
  EXPECT_EQ(testing::ReadAll(victim), "precious");
  Png png;
  EXPECT_EQ(DecodePng(tmp.File("frames/frame_00000.png"), &png), "");
  for (const std::string& f : kept)
    EXPECT_EQ(testing::ReadAll(tmp.File("frames/" + f)), "mine") << f;
}

// The video goes to a temporary ffmpeg writes through a descriptor, renamed
// into place: its folder is made, a name starting with '-' is a file, a
// symlink at the name is replaced (its target kept), an unfinished video
// leaves the previous file, no temporary stays behind.
TEST(RenderTest, VideoSinkWritesAtomicallyIntoANewFolder) {
  if (std::system("command -v ffmpeg >/dev/null 2>&1") != 0) {
    GTEST_SKIP() << "ffmpeg not on PATH";
  }
  testing::TempDir tmp;
  const std::string video = tmp.File("new/folder/-v.mp4");
  auto write = [&](bool close) {
    std::unique_ptr<FrameSink> sink = MakeVideoSink(video, 4, 2, 10.0);
    for (int i = 0; i < 3; ++i)
      sink->Write(std::vector<unsigned char>(4 * 2 * 3, 40 * i));
    if (close) sink->Close();
  };
  write(true);
  ASSERT_TRUE(std::filesystem::is_regular_file(video));
  EXPECT_EQ(
      std::system(("ffmpeg -v error -i '" + video + "' -f null -").c_str()), 0);
  const std::string first = testing::ReadAll(video);
  write(false);  // destroyed before Close: a render that failed
  EXPECT_EQ(testing::ReadAll(video), first);
  const std::string victim = tmp.Write("victim", "precious");
  std::filesystem::remove(video);
  std::filesystem::create_symlink(victim, video);
  write(true);
  EXPECT_FALSE(std::filesystem::is_symlink(video));
  EXPECT_EQ(testing::ReadAll(victim), "precious");
  EXPECT_TRUE(std::filesystem::is_regular_file(video));
  size_t files = 0;
  for (const auto& e :
       std::filesystem::directory_iterator(tmp.File("new/folder"))) {
    EXPECT_EQ(e.path().filename(), "-v.mp4");
    ++files;
  }
  EXPECT_EQ(files, 1u);
  // A name that is no video container is bad input before anything runs.
  EXPECT_THROW(MakeVideoSink(tmp.File("v.txt"), 4, 2, 10.0), InputError);
  EXPECT_THROW(CheckVideoOutput("-y", 4, 2), InputError);
}

// ------------------------------------------------- GL backend selection

TEST(RenderTest, GlBackendNames) {
  EXPECT_EQ(ParseGlBackend("auto"), GlBackend::kAuto);
  EXPECT_EQ(ParseGlBackend("osmesa"), GlBackend::kOsmesa);
  EXPECT_EQ(ParseGlBackend("egl"), GlBackend::kEgl);
  for (GlBackend b : {GlBackend::kAuto, GlBackend::kOsmesa, GlBackend::kEgl}) {
    EXPECT_EQ(ParseGlBackend(GlBackendName(b)), b);
  }
  try {
    ParseGlBackend("glx");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.path(), "ORTHOLAB_GL");
    EXPECT_NE(e.message().find("auto, osmesa or egl"), std::string::npos);
    EXPECT_NE(e.message().find("'glx'"), std::string::npos);
  }
}

// MuJoCo loads GL functions once per process: after an OSMesa renderer, EGL
// is refused with a clear error (not a renderer drawing with OSMesa's
// functions in an EGL context).
TEST(RenderTest, OneBackendPerProcess) {
  ModelPtr m = LoadModelFromString(kSpringXml);
  MAKE_RENDERER_OR_SKIP(renderer, m.get(), 32, 24, "", GlBackend::kOsmesa);
  EXPECT_EQ(renderer->backend(), GlBackend::kOsmesa);
  try {
    OffscreenRenderer egl(m.get(), 32, 24, "", GlBackend::kEgl);
    FAIL() << "expected NoGlBackendError";
  } catch (const NoGlBackendError& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind("no GL backend: EGL was asked for", 0), 0u) << what;
    EXPECT_NE(what.find("already bound to OSMesa"), std::string::npos) << what;
  }
  // auto follows the process's backend
  OffscreenRenderer again(m.get(), 32, 24, "", GlBackend::kAuto);
  EXPECT_EQ(again.backend(), GlBackend::kOsmesa);
}

// The binary, with an environment: `env` is prepended to the command line.
struct RenderCli {
  int code;         // exit code, -1 when killed by a signal
  std::string err;  // stderr
};

RenderCli RunRender(const testing::TempDir& dir, const std::string& env,
                    const std::string& args) {
  const std::string err = dir.File("stderr.txt");
  const std::string cmd = "env " + env + " " + ORTHOLAB_BINARY + " render " +
                          ORTHOLAB_TEST_SOURCE_DIR +
                          "/experiments/spring_1dof_impedance.json " + args +
                          " >" + dir.File("stdout.txt") + " 2>" + err;
  const int status = std::system(cmd.c_str());
  std::ifstream f(err);
  std::stringstream text;
  text << f.rdbuf();
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, text.str()};
}

// The last line of stderr (the GL stack may print warnings before it).
std::string LastLine(const std::string& text) {
  std::string t = text;
  while (!t.empty() && t.back() == '\n') t.pop_back();
  const size_t nl = t.rfind('\n');
  return nl == std::string::npos ? t : t.substr(nl + 1);
}

// GALLIUM_DRIVER naming no driver is a real misconfiguration: Mesa's OSMesa
// then crashes inside OSMesaCreateContextExt, and its EGL fails to
// initialise. ortholab must report it, exit 4, and write nothing.
constexpr const char* kNoGalliumDriver = "GALLIUM_DRIVER=no_such_driver";
// glvnd's vendor list pointing nowhere: libEGL finds no implementation.
constexpr const char* kNoEglVendor =
    "__EGL_VENDOR_LIBRARY_FILENAMES=/nonexistent/egl_vendor.json";

TEST(RenderTest, OsmesaThatCannotStartIsAClearErrorNotACrash) {
  testing::TempDir dir;
  RenderCli r =
      RunRender(dir, std::string("ORTHOLAB_GL=osmesa ") + kNoGalliumDriver,
                "--set duration=0.05 --frames " + dir.File("frames"));
  EXPECT_EQ(r.code, 4) << r.err;
  const std::string line = LastLine(r.err);
  EXPECT_EQ(line.rfind("ortholab: no GL backend: OSMesa: ", 0), 0u) << r.err;
  EXPECT_NE(line.find("(ORTHOLAB_GL=osmesa)"), std::string::npos) << line;
  EXPECT_EQ(line.find("EGL"), std::string::npos) << "EGL was not asked for";
  EXPECT_FALSE(std::filesystem::exists(dir.File("frames")));
}

TEST(RenderTest, EglThatCannotStartIsAClearError) {
  testing::TempDir dir;
  RenderCli r = RunRender(dir, std::string("ORTHOLAB_GL=egl ") + kNoEglVendor,
                          "--set duration=0.05 --out " + dir.File("v.mp4"));
  EXPECT_EQ(r.code, 4) << r.err;
  const std::string line = LastLine(r.err);
  EXPECT_EQ(line.rfind("ortholab: no GL backend: EGL: ", 0), 0u) << r.err;
  EXPECT_EQ(line.find("OSMesa"), std::string::npos) << line;
  EXPECT_FALSE(std::filesystem::exists(dir.File("v.mp4")));
}

TEST(RenderTest, AutoReportsEveryBackendTried) {
  testing::TempDir dir;
  RenderCli r = RunRender(
      dir, std::string("ORTHOLAB_GL= ") + kNoGalliumDriver + " " + kNoEglVendor,
      "--set duration=0.05 --out " + dir.File("v.mp4"));
  EXPECT_EQ(r.code, 4) << r.err;
  const std::string line = LastLine(r.err);
  const size_t osmesa = line.find("OSMesa: "), egl = line.find("; EGL: ");
  EXPECT_EQ(line.rfind("ortholab: no GL backend: OSMesa: ", 0), 0u) << r.err;
  EXPECT_NE(egl, std::string::npos) << line;
  EXPECT_LT(osmesa, egl);  // tried in order
  EXPECT_NE(line.find("(ORTHOLAB_GL=auto)"), std::string::npos) << line;
  EXPECT_FALSE(std::filesystem::exists(dir.File("v.mp4")));
}

TEST(RenderTest, BadBackendNameIsBadInput) {
  testing::TempDir dir;
  RenderCli r =
      RunRender(dir, "ORTHOLAB_GL=vulkan", "--frames " + dir.File("frames"));
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("ORTHOLAB_GL"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("'vulkan'"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.File("frames")));
}

// Decodes the PNG at `path` into `px`; the pixels' variance, -1 when it is
// not a valid PNG (the reason is reported as a test failure).
double FileVariance(const std::string& path, std::vector<unsigned char>* px) {
  Png png;
  const std::string error = DecodePng(path, &png);
  if (!error.empty()) {
    ADD_FAILURE() << path << ": " << error;
    return -1.0;
  }
  *px = png.rgb;
  return Variance(*px);
}

// EGL renders the same experiment (in its own process: this one may already
// be bound to OSMesa). Skipped, with the reason, where EGL cannot start.
TEST(RenderTest, EglRendersFramesThatFollowTheMotion) {
  testing::TempDir dir;
  RenderCli r = RunRender(dir, "ORTHOLAB_GL=egl",
                          "--set duration=0.2 --fps 20 --width 160 "
                          "--height 120 --frames " +
                              dir.File("frames"));
  if (r.code == 4 && r.err.find("no GL backend: EGL: ") != std::string::npos) {
    GTEST_SKIP() << LastLine(r.err);
  }
  ASSERT_EQ(r.code, 0) << r.err;
  std::vector<unsigned char> a, b;
  EXPECT_GT(FileVariance(dir.File("frames/frame_00000.png"), &a), 0.0);
  EXPECT_GT(FileVariance(dir.File("frames/frame_00003.png"), &b), 0.0);
  ASSERT_EQ(a.size(), 160u * 120u * 3u);
  ASSERT_EQ(b.size(), a.size());
  EXPECT_GT(DistinctColors(a), 1u);
  EXPECT_GT(AbsDiff(a, b), 0);
  EXPECT_FALSE(std::filesystem::exists(dir.File("frames/frame_00004.png")));
}

TEST(RenderTest, RenderOutStartingWithADashIsAFileInTheWorkingFolder) {
  if (std::system("command -v ffmpeg >/dev/null 2>&1") != 0) {
    GTEST_SKIP() << "ffmpeg not on PATH";
  }
  testing::TempDir dir;
  RenderCli r = RunRender(dir, "-C " + dir.path(),
                          "--set duration=0.05 --width 64 --height 48 "
                          "--out=-x.mp4");
  if (r.code == 4 && r.err.find("no GL backend") != std::string::npos)
    GTEST_SKIP() << LastLine(r.err);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(std::filesystem::is_regular_file(dir.File("-x.mp4")));
}

}  // namespace
}  // namespace ortholab
