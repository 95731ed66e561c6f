// lightwire-scenegen: writes one of the project's procedural scenes as glTF 2.0 + sidecar.
//
//   lightwire-scenegen --scene cornell|atrium|fog --out DIR
//
// Writes DIR/<scene>.gltf, DIR/<scene>.bin and DIR/<scene>.lightwire.json and prints a one-line
// summary. Output is byte-identical between runs, so the committed cornell files can be checked
// against a fresh run with cmp.
#include <cstdio>
#include <exception>
#include <filesystem>
#include <string>
#include <string_view>

#include "scenes/generator/gltf_writer.h"
#include "scenes/generator/scene_model.h"

namespace {

constexpr const char* kUsage =
    "usage: lightwire-scenegen --scene cornell|atrium|fog --out DIR\n"
    "\n"
    "Generates a lightwire scene: DIR/<scene>.gltf (glTF 2.0, KHR_lights_punctual),\n"
    "DIR/<scene>.bin (its buffer) and DIR/<scene>.lightwire.json (the sidecar).\n"
    "\n"
    "options:\n"
    "  --scene NAME   cornell  Cornell box (metres), one spot light, ~1k triangles\n"
    "                 atrium   Sponza-like courtyard hall, 7 lights, ~200k triangles\n"
    "                 fog      hall in a homogeneous medium, spot light through a window, pillars\n"
    "  --out DIR      output directory (created if missing)\n"
    "  -h, --help     show this help\n";

int usageError(const std::string& message) {
    std::fprintf(stderr, "lightwire-scenegen: %s\n%s", message.c_str(),
                 "usage: lightwire-scenegen --scene cornell|atrium|fog --out DIR  (see --help)\n");
    return 2;
}

}  // namespace

int main(int argc, char** argv) {
    std::string scene;
    std::string out;
    for (int i = 1; i < argc; ++i) {
        const std::string_view arg = argv[i];
        if (arg == "-h" || arg == "--help") {
            std::fputs(kUsage, stdout);
            return 0;
        }
        std::string* target = nullptr;
        std::string_view flag = arg;
        std::string_view inlineValue;
        bool hasInline = false;
        if (const auto eq = arg.find('='); arg.starts_with("--") && eq != std::string_view::npos) {
            flag = arg.substr(0, eq);
            inlineValue = arg.substr(eq + 1);
            hasInline = true;
        }
        if (flag == "--scene") {
            target = &scene;
        } else if (flag == "--out") {
            target = &out;
        } else {
            return usageError("unknown argument '" + std::string(arg) + "'");
        }
        if (!target->empty()) {
            return usageError(std::string(flag) + " given more than once");
        }
        if (hasInline) {
            *target = std::string(inlineValue);
        } else if (i + 1 < argc) {
            *target = argv[++i];
        }
        if (target->empty()) {
            return usageError(std::string(flag) + " needs a value");
        }
    }
    if (scene.empty()) return usageError("missing --scene");
    if (out.empty()) return usageError("missing --out");

    try {
        lightwire::scenegen::Scene s;
        if (scene == "cornell") {
            s = lightwire::scenegen::buildCornell();
        } else if (scene == "atrium") {
            s = lightwire::scenegen::buildAtrium();
        } else if (scene == "fog") {
            s = lightwire::scenegen::buildFog();
        } else {
            return usageError("unknown scene '" + scene + "' (expected cornell, atrium or fog)");
        }
        const auto files = lightwire::scenegen::writeScene(s, out);
        std::printf("%s\n", lightwire::scenegen::summarize(s).c_str());
        std::printf("  wrote %s, %s, %s\n", files.gltf.string().c_str(), files.bin.string().c_str(),
                    files.sidecar.string().c_str());
    } catch (const std::exception& e) {
        std::fprintf(stderr, "lightwire-scenegen: error: %s\n", e.what());
        return 1;
    }
    return 0;
}
