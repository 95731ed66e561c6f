#include "client/gl/clustered_overlay.h"

#include "shared/log.h"

#ifdef LW_HAVE_IMGUI
#include <imgui.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>
#endif

namespace lw::gl {

#ifdef LW_HAVE_IMGUI

std::unique_ptr<Overlay> Overlay::create(GLFWwindow* window) {
    IMGUI_CHECKVERSION();
    ImGui::CreateContext();
    ImGui::GetIO().IniFilename = nullptr;  // no imgui.ini beside the binary
    ImGui::StyleColorsDark();
    // Chains to the callbacks already installed (GlfwWindow's), so the fly camera keeps working.
    if (!ImGui_ImplGlfw_InitForOpenGL(window, true) || !ImGui_ImplOpenGL3_Init("#version 300 es")) {
        log::warn("overlay: Dear ImGui failed to initialise; the window title carries the numbers instead");
        ImGui::DestroyContext();
        return nullptr;
    }
    return std::unique_ptr<Overlay>(new Overlay());
}

Overlay::~Overlay() {
    ImGui_ImplOpenGL3_Shutdown();
    ImGui_ImplGlfw_Shutdown();
    ImGui::DestroyContext();
}

bool Overlay::wantsInput() const { return ImGui::GetIO().WantCaptureMouse || ImGui::GetIO().WantCaptureKeyboard; }

void Overlay::draw(OverlayState& s) {
    ImGui_ImplOpenGL3_NewFrame();
    ImGui_ImplGlfw_NewFrame();
    ImGui::NewFrame();
    ImGui::SetNextWindowPos(ImVec2(8, 8), ImGuiCond_FirstUseEver);
    ImGui::SetNextWindowBgAlpha(0.75f);
    ImGui::Begin("lightwire", nullptr, ImGuiWindowFlags_AlwaysAutoResize);
    ImGui::Text("frame  %.1f ms  (%.0f fps)", s.frameMs, s.fps);
    ImGui::Text("lights %d (%u in view)", s.lights, s.lightsInView);
    if (s.shadingMode != 2)
        ImGui::Text("%s %u, pairs %llu, assign %.2f ms", s.shadingMode == 1 ? "tiles" : "clusters", s.clusters, s.pairs, s.assignMs);
    ImGui::Text("cluster data %.2f MiB", s.clusterMiB);
    // Past the GPU's texture capacity the renderer keeps the brightest lights: say so where it is seen.
    if (s.droppedPairs > 0 || s.lightsDropped > 0)
        ImGui::TextColored(ImVec4(1.0f, 0.4f, 0.3f, 1.0f), "over GPU capacity: %u lights, %llu pairs dropped (dimmest)", s.lightsDropped,
                           s.droppedPairs);
    ImGui::Text("server %s", s.connection.c_str());
    ImGui::Text("received %.1f KiB/s", s.bytesPerSecond / 1024.0);
    ImGui::Separator();
    ImGui::RadioButton("clustered", &s.shadingMode, 0);
    ImGui::SameLine();
    ImGui::RadioButton("tiled", &s.shadingMode, 1);
    ImGui::SameLine();
    ImGui::RadioButton("brute force", &s.shadingMode, 2);
    ImGui::Checkbox("heat map (lights per pixel)", &s.heatmap);
    if (s.heatmap) ImGui::SliderFloat("red at", &s.heatmapMax, 1.0f, 256.0f, "%.0f lights");
    ImGui::TextWrapped("%s", s.passes.c_str());
    ImGui::TextDisabled("WASD/QE fly, right mouse look, 1/2/3 mode, H heat map");
    ImGui::End();
    ImGui::Render();
    ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
}

#else

std::unique_ptr<Overlay> Overlay::create(GLFWwindow*) {
    log::warn("overlay: built without Dear ImGui (libimgui-dev); the window title carries the numbers instead");
    return nullptr;
}
Overlay::~Overlay() = default;
bool Overlay::wantsInput() const { return false; }
void Overlay::draw(OverlayState&) {}

#endif

}  // namespace lw::gl
