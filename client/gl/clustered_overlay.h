#pragma once
// The --window client's overlay: Dear ImGui (Debian's libimgui-dev 1.86, its GLFW backend from
// libimgui.a and its OpenGL3 backend compiled for ES 3.0 from the source Debian ships, see
// client/CMakeLists.txt). Shows frame time, lights, clusters, connection state and bytes/s; switches the
// shading mode and the heat map live. Without ImGui at build time (LW_HAVE_IMGUI undefined) it does
// nothing and create() says so once; the window title still carries the numbers.
#include <memory>
#include <string>

struct GLFWwindow;

namespace lw::gl {

struct OverlayState {
    // Shown:
    double frameMs = 0.0;
    double fps = 0.0;
    int lights = 0;
    unsigned lightsInView = 0;
    unsigned clusters = 0;
    unsigned long long pairs = 0;
    double assignMs = 0.0;
    std::string passes;      // PassTimer::report()
    std::string connection;  // e.g. "connected to 127.0.0.1:7447" or "no server"
    double bytesPerSecond = 0.0;
    double clusterMiB = 0.0;
    unsigned long long droppedPairs = 0;  // light-cluster pairs past the index texture's capacity
    unsigned lightsDropped = 0;           // lights past the light texture's capacity
    // Edited by the user:
    int shadingMode = 0;  // 0 clustered, 1 tiled, 2 brute (ShadingMode's order)
    bool heatmap = false;
    float heatmapMax = 32.0f;
};

class Overlay {
public:
    // Needs the window's context current. Returns null when the build has no ImGui.
    static std::unique_ptr<Overlay> create(GLFWwindow* window);
    ~Overlay();
    Overlay(const Overlay&) = delete;
    Overlay& operator=(const Overlay&) = delete;

    // Builds and draws the overlay over the bound default framebuffer; may change `state`'s editable part.
    void draw(OverlayState& state);
    // True while ImGui wants the mouse/keyboard (the fly camera should then ignore them).
    bool wantsInput() const;

private:
    Overlay() = default;
};

}  // namespace lw::gl
