#include "shared/scene.h"

#include <cmath>
#include <fstream>

#include <gtest/gtest.h>

#include "shared/scene_path.h"

namespace lw {
namespace {

namespace fs = std::filesystem;

class TempDir {
public:
    TempDir() : path_(fs::temp_directory_path() / ("lw_scene_test_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" +
                                                   ::testing::UnitTest::GetInstance()->current_test_info()->name())) {
        fs::create_directories(path_);
    }
    ~TempDir() { fs::remove_all(path_); }
    fs::path write(const std::string& name, const std::string& text) const {
        std::ofstream(path_ / name, std::ios::binary) << text;
        return path_ / name;
    }

private:
    fs::path path_;
};

// One triangle in a buffer embedded as a data URI: 3 positions (36 bytes) + 3 uint16 indices.
std::string triangleGltf(const std::string& extraTopLevel = "", const std::string& mode = "4",
                         const std::string& bufferUri = "data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAAAAABAAIAAAA=") {
    return R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],
      "nodes":[{"mesh":0}],
      "meshes":[{"name":"tri","primitives":[{"attributes":{"POSITION":0},"indices":1,"mode":)" + mode + R"(}]}],
      "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]},
                   {"bufferView":1,"componentType":5123,"count":3,"type":"SCALAR"}],
      "bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":36},{"buffer":0,"byteOffset":36,"byteLength":6}],
      "buffers":[{"byteLength":44,"uri":")" + bufferUri + R"("}])" + extraTopLevel + "}";
}

void replaceOnce(std::string& text, const std::string& from, const std::string& to) {
    const size_t at = text.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    text.replace(at, from.size(), to);
}

// Loading `file` fails with a message naming `named` (default: the file itself) and holding `fragment`.
void expectError(const fs::path& file, const std::string& fragment, const fs::path& named = {}) {
    const fs::path blamed = named.empty() ? file : named;
    try {
        loadScene(file);
        FAIL() << "loading " << file << " should have failed";
    } catch (const SceneError& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find(blamed.filename().string()), std::string::npos) << "error does not name the file: " << what;
        EXPECT_NE(what.find(fragment), std::string::npos) << "expected '" << fragment << "' in: " << what;
    }
}

TEST(SceneLoading, MinimalTriangleLoads) {
    TempDir dir;
    const Scene s = loadScene(dir.write("tri.gltf", triangleGltf()));
    ASSERT_EQ(s.meshes.size(), 1u);
    EXPECT_EQ(s.triangleCount(), 1u);
    // Normals were missing and are computed: the triangle lies in z = 0.
    EXPECT_NEAR(std::abs(s.meshes[0].normals[0].z), 1.0f, 1e-6f);
    EXPECT_TRUE(s.bounds.valid());
}

TEST(SceneLoading, MalformedFilesGiveErrorsNamingTheFile) {
    TempDir dir;
    expectError(dir.write("missing.gltf", "").parent_path() / "nope.gltf", "no such file");
    expectError(dir.write("garbage.gltf", "{ this is not json"), "not a valid glTF");
    expectError(dir.write("lines.gltf", triangleGltf("", "1")), "triangles");
    expectError(dir.write("nobuffer.gltf", triangleGltf("", "4", "nobuffer.bin")), "not a valid glTF");
    expectError(dir.write("wrong.txt", triangleGltf()), "expected a .gltf or .glb");
    // An index past the vertex count: indices 0, 1, 7.
    expectError(dir.write("badindex.gltf", triangleGltf("", "4",
                                                        "data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAAAAABAAcAAAA=")),
                "vertices");
}

TEST(SceneLoading, LightsNeedAKnownTypeAndGetAFiniteRange) {
    TempDir dir;
    const std::string lights = R"(,"extensionsUsed":["KHR_lights_punctual"],"extensions":{"KHR_lights_punctual":{"lights":[{"name":"bulb","type":"point","intensity":5}]}})";
    std::string text = triangleGltf(lights);
    // Attach the light to a second node.
    replaceOnce(text, R"("nodes":[{"mesh":0}])", R"("nodes":[{"mesh":0},{"translation":[0,1,0],"extensions":{"KHR_lights_punctual":{"light":0}}}])");
    replaceOnce(text, R"("scenes":[{"nodes":[0]}])", R"("scenes":[{"nodes":[0,1]}])");
    const Scene s = loadScene(dir.write("light.gltf", text));
    ASSERT_EQ(s.lights.size(), 1u);
    EXPECT_EQ(s.lights[0].light.type, LightType::Point);
    EXPECT_TRUE(std::isfinite(s.lights[0].light.rangeMeters));
    EXPECT_GT(s.lights[0].light.rangeMeters, 1.0f);
    EXPECT_FLOAT_EQ(s.lights[0].light.position.y, 1.0f);

    std::string bad = text;
    replaceOnce(bad, R"("type":"point")", R"("type":"area")");
    expectError(dir.write("badlight.gltf", bad), "expected point, spot or directional");
}

TEST(SceneLoading, SidecarErrorsNameTheSidecar) {
    TempDir dir;
    dir.write("side.gltf", triangleGltf());
    const fs::path sidecar = dir.write("side.lightwire.json", R"({"lightwire": 1, "lights": {"ghost": {"castsIndirect": false}}})");
    try {
        loadScene(sidecar.parent_path() / "side.gltf");
        FAIL() << "a sidecar naming a missing light must fail";
    } catch (const SceneError& e) {
        EXPECT_NE(std::string(e.what()).find("side.lightwire.json"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("ghost"), std::string::npos) << e.what();
    }
    dir.write("side.lightwire.json", R"({"lightwire": 2})");
    expectError(sidecar.parent_path() / "side.gltf", "version", sidecar);
}

TEST(SceneLoading, CornellHasOneDownwardSpotAndColouredWalls) {
    const Scene s = loadScene(fs::path(LW_SCENES_DIR) / "cornell" / "cornell.gltf");
    ASSERT_GE(s.lights.size(), 1u);
    const Light& key = s.lights[0].light;
    EXPECT_EQ(key.type, LightType::Spot);
    EXPECT_LT(key.direction.y, -0.99f);
    // The cone stays below the horizon, so the ceiling gets no direct light.
    EXPECT_GT(key.cosOuter, 0.0f);
    bool red = false, green = false;
    for (const auto& m : s.materials) {
        red |= m.albedo.r > 2.0f * m.albedo.g;
        green |= m.albedo.g > 2.0f * m.albedo.r;
    }
    EXPECT_TRUE(red && green);
}

TEST(SceneLoading, AtriumIsLargeWithSeveralLights) {
    const Scene s = loadScene(resolveScenePath(std::string(LW_SCENES_DIR) + "/atrium/atrium.gltf"));
    EXPECT_GE(s.triangleCount(), 100000u);
    EXPECT_GE(s.lights.size(), 3u);
    for (const auto& l : s.lights) EXPECT_TRUE(std::isfinite(l.light.rangeMeters)) << l.name;
}

}  // namespace
}  // namespace lw
