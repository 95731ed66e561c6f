#include "client/gl/clustered_renderer.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>

#include <glm/gtc/type_ptr.hpp>

#include "client/gl/shader.h"
#include "shared/log.h"
#include "shaders_embedded.h"  // generated from client/shaders/ at build time

namespace lw::gl {
namespace {

ClusterView clusterViewOf(const Camera& camera, int width, int height) {
    ClusterView v;
    v.width = width;
    v.height = height;
    v.yfovRadians = camera.yfovRadians;
    v.nearMeters = camera.nearMeters;
    v.farMeters = camera.farMeters;
    return v;
}

float importance(const Light& l) { return std::max({l.intensity.r, l.intensity.g, l.intensity.b}); }

}  // namespace

const char* toString(ShadingMode mode) {
    switch (mode) {
        case ShadingMode::Clustered: return "clustered";
        case ShadingMode::Tiled: return "tiled";
        case ShadingMode::Brute: return "brute";
    }
    return "unknown";
}

bool parseShadingMode(const std::string& text, ShadingMode& mode) {
    if (text == "clustered") mode = ShadingMode::Clustered;
    else if (text == "tiled") mode = ShadingMode::Tiled;
    else if (text == "brute") mode = ShadingMode::Brute;
    else return false;
    return true;
}

std::unique_ptr<ClusteredRenderer> ClusteredRenderer::create(const Scene& scene, std::string& error, const ClusterConfig& config,
                                                             const Es3LightVolumeSettings& volumetric) {
    std::unique_ptr<ClusteredRenderer> r(new ClusteredRenderer());
    r->config_ = config;
    r->forward_ = compileProgram(kShader_forward_vert, kShader_forward_frag, "forward", error);
    if (!r->forward_) return nullptr;
    r->clustered_ = compileProgram(kShader_clustered_vert, kShader_clustered_frag, "clustered", error);
    if (!r->clustered_) return nullptr;
    r->depth_ = compileProgram(kShader_clustered_vert, kShader_tiled_depth_frag, "tiled_depth", error);
    if (!r->depth_) return nullptr;
    r->depthOnly_ = compileProgram(kShader_clustered_vert, kShader_depth_only_frag, "depth_only", error);
    if (!r->depthOnly_) return nullptr;

    GLuint p = r->forward_.handle();
    r->uf_.clipFromWorld = glGetUniformLocation(p, "uClipFromWorld");
    r->uf_.lights = glGetUniformLocation(p, "uLights");
    r->uf_.lightCount = glGetUniformLocation(p, "uLightCount");
    r->uf_.cameraPosition = glGetUniformLocation(p, "uCameraPosition");
    r->uf_.ambient = glGetUniformLocation(p, "uAmbient");
    r->uf_.exposure = glGetUniformLocation(p, "uExposure");
    r->uf_.displayOutput = glGetUniformLocation(p, "uDisplayOutput");
    r->uf_.hasMedium = glGetUniformLocation(p, "uHasMedium");
    r->uf_.extinction = glGetUniformLocation(p, "uExtinction");
    r->uf_.airlight = glGetUniformLocation(p, "uAirlight");
    p = r->clustered_.handle();
    auto& u = r->uc_;
    u.clipFromWorld = glGetUniformLocation(p, "uClipFromWorld");
    u.viewFromWorld = glGetUniformLocation(p, "uViewFromWorld");
    u.lights = glGetUniformLocation(p, "uLights");
    u.ranges = glGetUniformLocation(p, "uClusterRanges");
    u.indices = glGetUniformLocation(p, "uLightIndices");
    u.globalCount = glGetUniformLocation(p, "uGlobalCount");
    u.cascadeCount = glGetUniformLocation(p, "uCascadeCount");
    u.depthBegin = glGetUniformLocation(p, "uCascadeDepthBegin");
    u.depthEnd = glGetUniformLocation(p, "uCascadeDepthEnd");
    u.invLogRatio = glGetUniformLocation(p, "uCascadeInvLogRatio");
    u.slices = glGetUniformLocation(p, "uCascadeSlices");
    u.tilePx = glGetUniformLocation(p, "uCascadeTilePx");
    u.tilesX = glGetUniformLocation(p, "uCascadeTilesX");
    u.tilesY = glGetUniformLocation(p, "uCascadeTilesY");
    u.first = glGetUniformLocation(p, "uCascadeFirst");
    u.cameraPosition = glGetUniformLocation(p, "uCameraPosition");
    u.ambient = glGetUniformLocation(p, "uAmbient");
    u.exposure = glGetUniformLocation(p, "uExposure");
    u.displayOutput = glGetUniformLocation(p, "uDisplayOutput");
    u.outputMode = glGetUniformLocation(p, "uOutputMode");
    u.heatmapMax = glGetUniformLocation(p, "uHeatmapMax");
    u.hasMedium = glGetUniformLocation(p, "uHasMedium");
    u.extinction = glGetUniformLocation(p, "uExtinction");
    u.airlight = glGetUniformLocation(p, "uAirlight");
    p = r->depth_.handle();
    r->ud_.clipFromWorld = glGetUniformLocation(p, "uClipFromWorld");
    r->ud_.viewFromWorld = glGetUniformLocation(p, "uViewFromWorld");
    r->ud_.packed = glGetUniformLocation(p, "uPacked");
    r->ud_.logNear = glGetUniformLocation(p, "uLogNear");
    r->ud_.invLogRange = glGetUniformLocation(p, "uInvLogRange");
    r->depthOnlyClipFromWorld_ = glGetUniformLocation(r->depthOnly_.handle(), "uClipFromWorld");

    r->mesh_ = SceneMesh::upload(scene);
    r->primaryMinDistance_ = kPrimaryMinDistanceFraction * scene.bounds.diagonal();
    r->vplMinDistance_ = kVplMinDistanceFraction * scene.bounds.diagonal();
    GLint maxSize = 2048;
    glGetIntegerv(GL_MAX_TEXTURE_SIZE, &maxSize);
    // ES 3.0 guarantees GL_MAX_TEXTURE_SIZE >= 2048: 512 lights a row, so >= 1,048,576 lights.
    r->gpuLightCapacity_ = static_cast<uint64_t>(kLightsPerRow) * static_cast<uint64_t>(std::max(2048, static_cast<int>(maxSize)));
    r->lightCapacity_ = r->gpuLightCapacity_;
    r->indexCapacity_ = r->textures_.indexCapacity();
    r->assigner_.setIndexCapacity(r->indexCapacity_);
    r->setLights({});
    // Null (nothing allocated) without a medium; null with `error` empty also when the context has no
    // float colour buffer, which Es3LightVolumes::create has logged.
    r->lightVolumes_ = Es3LightVolumes::create(scene, volumetric, error);
    if (!r->lightVolumes_ && !error.empty()) return nullptr;
    if (r->lightVolumes_) r->volumetricLights_ = scene.lightsAt(0.0);
    return r;
}

void ClusteredRenderer::setAssignThreads(unsigned threads) {
    assigner_ = ClusterAssigner(threads);
    assigner_.setIndexCapacity(indexCapacity_);
}

void ClusteredRenderer::limitCapacity(uint64_t maxIndices, uint64_t maxLights) {
    indexCapacity_ = maxIndices > 0 ? std::min(maxIndices, textures_.indexCapacity()) : textures_.indexCapacity();
    lightCapacity_ = maxLights > 0 ? std::min(maxLights, gpuLightCapacity_) : gpuLightCapacity_;
    assigner_.setIndexCapacity(indexCapacity_);
    lightsDirty_ = true;
}

void ClusteredRenderer::setLights(const std::vector<Light>& lights) {
    lights_ = lights;
    stats_.lightsDropped = 0;
    if (lights_.size() > lightCapacity_) {
        // Past what the light texture holds: keep the brightest, say so once.
        std::vector<uint32_t> order(lights_.size());
        std::iota(order.begin(), order.end(), 0u);
        std::nth_element(order.begin(), order.begin() + static_cast<ptrdiff_t>(lightCapacity_), order.end(),
                         [&](uint32_t a, uint32_t b) { return importance(lights_[a]) > importance(lights_[b]); });
        order.resize(lightCapacity_);
        std::sort(order.begin(), order.end());
        std::vector<Light> kept;
        kept.reserve(order.size());
        for (uint32_t i : order) kept.push_back(lights_[i]);
        stats_.lightsDropped = static_cast<uint32_t>(lights_.size() - kept.size());
        if (!warnedLightCap_) {
            warnedLightCap_ = true;
            log::warn("{} lights but the light texture holds {} on this GPU: shading the brightest only (logged once)", lights_.size(),
                      lightCapacity_);
        }
        lights_.swap(kept);
    }
    lightTexture_.upload(lights_, primaryMinDistance_, vplMinDistance_);
    lightsDirty_ = true;
}

void ClusteredRenderer::setVolumetricLights(const std::vector<Light>& sceneLights) {
    // 14 four-byte fields and no padding, so bytes compare values.
    static_assert(sizeof(Light) == 56, "Light compared with memcmp");
    if (sceneLights.size() == volumetricLights_.size() &&
        (sceneLights.empty() || std::memcmp(sceneLights.data(), volumetricLights_.data(), sceneLights.size() * sizeof(Light)) == 0))
        return;
    volumetricLights_ = sceneLights;
    volumetricDirty_ = true;
}

void ClusteredRenderer::drawGeometry() const {
    mesh_.draw();
}

void ClusteredRenderer::depthPrepass(const FrameParams& params, const glm::mat4& clipFromWorld, const glm::mat4& viewFromWorld, int width,
                                     int height) {
    GLint previous = 0;
    glGetIntegerv(GL_DRAW_FRAMEBUFFER_BINDING, &previous);
    if (!prepassTarget_ || prepassTarget_.width() != width || prepassTarget_.height() != height) {
        std::string error;
        prepassTarget_ = RenderTarget::create(width, height, true, error);
        if (!prepassTarget_) log::error("tiled shading: cannot create the depth pre-pass target: {}", error);
    }
    const Camera& cam = params.camera;
    const Cascade& k = tiles_.cascades().front();
    tileMin_.assign(tiles_.clusterCount(), 1e30f);
    tileMax_.assign(tiles_.clusterCount(), -1e30f);
    if (prepassTarget_) {
        prepassTarget_.bind();
        glClearColor(0.0f, 0.0f, 0.0f, 0.0f);
        glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
        glUseProgram(depth_.handle());
        glUniformMatrix4fv(ud_.clipFromWorld, 1, GL_FALSE, glm::value_ptr(clipFromWorld));
        glUniformMatrix4fv(ud_.viewFromWorld, 1, GL_FALSE, glm::value_ptr(viewFromWorld));
        const bool packed = !prepassTarget_.isFloat();
        const float logNear = std::log(cam.nearMeters), logRange = std::log(cam.farMeters / cam.nearMeters);
        glUniform1i(ud_.packed, packed ? 1 : 0);
        glUniform1f(ud_.logNear, logNear);
        glUniform1f(ud_.invLogRange, 1.0f / logRange);
        drawGeometry();
        // §5.2 step 3: the read-back stall tiled shading needs and clustered shading avoids.
        const std::vector<float> rgba = prepassTarget_.readRgba();  // row 0 = top
        for (int y = 0; y < height; ++y) {
            const int glY = height - 1 - y;
            const int ty = glY / k.tilePx;
            for (int x = 0; x < width; ++x) {
                const float* px = &rgba[(static_cast<size_t>(y) * width + x) * 4];
                float dmin, dmax;
                if (!packed) {
                    if (px[1] < 0.5f) continue;  // no surface
                    dmin = dmax = px[0];
                } else {
                    if (px[3] < 0.5f) continue;
                    const double q = std::round(px[0] * 255.0) * 65536.0 + std::round(px[1] * 255.0) * 256.0 + std::round(px[2] * 255.0);
                    // One quantum either way keeps the bounds conservative.
                    dmin = std::exp(logNear + static_cast<float>((q - 1.0) / 16777215.0) * logRange);
                    dmax = std::exp(logNear + static_cast<float>((q + 1.0) / 16777215.0) * logRange);
                }
                const size_t t = static_cast<size_t>(ty) * k.tilesX + static_cast<size_t>(x / k.tilePx);
                tileMin_[t] = std::min(tileMin_[t], dmin);
                tileMax_[t] = std::max(tileMax_[t], dmax);
            }
        }
    }
    glBindFramebuffer(GL_FRAMEBUFFER, static_cast<GLuint>(previous));
}

void ClusteredRenderer::setClusterUniforms(const ClusterGrid& grid, uint32_t globalCount) {
    const auto& cs = grid.cascades();
    const int n = static_cast<int>(cs.size());
    float begin[kMaxCascades] = {}, end[kMaxCascades] = {}, inv[kMaxCascades] = {};
    GLint slices[kMaxCascades] = {}, tile[kMaxCascades] = {}, tx[kMaxCascades] = {}, ty[kMaxCascades] = {}, first[kMaxCascades] = {};
    for (int i = 0; i < n; ++i) {
        const Cascade& c = cs[static_cast<size_t>(i)];
        begin[i] = c.depthBegin;
        end[i] = c.depthEnd;
        inv[i] = c.invSliceLogRatio;
        slices[i] = c.slices;
        tile[i] = c.tilePx;
        tx[i] = c.tilesX;
        ty[i] = c.tilesY;
        first[i] = static_cast<GLint>(c.firstCluster);
    }
    glUniform1i(uc_.cascadeCount, n);
    glUniform1fv(uc_.depthBegin, kMaxCascades, begin);
    glUniform1fv(uc_.depthEnd, kMaxCascades, end);
    glUniform1fv(uc_.invLogRatio, kMaxCascades, inv);
    glUniform1iv(uc_.slices, kMaxCascades, slices);
    glUniform1iv(uc_.tilePx, kMaxCascades, tile);
    glUniform1iv(uc_.tilesX, kMaxCascades, tx);
    glUniform1iv(uc_.tilesY, kMaxCascades, ty);
    glUniform1iv(uc_.first, kMaxCascades, first);
    glUniform1i(uc_.globalCount, static_cast<GLint>(globalCount));
}

// The light volumes' airlight target for this view (thesis §3.1, Paper II), rerendered only when the
// camera, the viewport or the volumetric lights changed. Returns whether the frame composes a medium.
bool ClusteredRenderer::updateAirlight(const Camera& cam, const glm::mat4& clipFromWorld, OutputMode output, int width, int height) {
    const bool medium = lightVolumes_ && output == OutputMode::Radiance;
    const bool volumetricStale = volumetricDirty_ || width != volumetricWidth_ || height != volumetricHeight_ ||
                                 std::memcmp(&volumetricClipFromWorld_, &clipFromWorld, sizeof(glm::mat4)) != 0;
    if (medium && volumetricStale) {
        GLint previous = 0;
        glGetIntegerv(GL_DRAW_FRAMEBUFFER_BINDING, &previous);
        lightVolumes_->render(cam, volumetricLights_, mesh_, width, height, &timer_);
        glBindFramebuffer(GL_FRAMEBUFFER, static_cast<GLuint>(previous));
        glViewport(0, 0, width, height);
        glEnable(GL_DEPTH_TEST);
        glDepthFunc(GL_LESS);
        volumetricDirty_ = false;
        volumetricClipFromWorld_ = clipFromWorld;
        volumetricWidth_ = width;
        volumetricHeight_ = height;
    }
    return medium;
}

// L = L_d exp(-beta t) + L_a in the shader that is about to draw (clustered.frag, forward.frag).
void ClusteredRenderer::bindMedium(bool medium, GLint hasMedium, GLint extinction, GLint airlight) {
    glUniform1i(hasMedium, medium ? 1 : 0);
    if (!medium) return;
    glUniform3fv(extinction, 1, glm::value_ptr(lightVolumes_->extinction()));
    glActiveTexture(GL_TEXTURE3);
    glBindTexture(GL_TEXTURE_2D, lightVolumes_->airlightTexture());
    glUniform1i(airlight, 3);
}

void ClusteredRenderer::render(const FrameParams& params, ShadingMode mode, OutputMode output, int width, int height) {
    const Camera& cam = params.camera;
    const glm::mat4 viewFromWorld = cam.viewFromWorld();
    const glm::mat4 clipFromWorld = cam.clipFromView(static_cast<float>(width) / static_cast<float>(height)) * viewFromWorld;
    const ClusterView view = clusterViewOf(cam, width, height);
    stats_.mode = mode;
    stats_.assigned = false;
    glViewport(0, 0, width, height);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDisable(GL_CULL_FACE);  // surfaces are two-sided, as in the light transport

    // Brute force shading its own image: every light at every fragment (forward.frag).
    if (mode == ShadingMode::Brute && output == OutputMode::Radiance) {
        const bool medium = updateAirlight(cam, clipFromWorld, output, width, height);
        timer_.begin("Forward");
        glClearColor(0.0f, 0.0f, 0.0f, 1.0f);
        glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
        glUseProgram(forward_.handle());
        glUniformMatrix4fv(uf_.clipFromWorld, 1, GL_FALSE, glm::value_ptr(clipFromWorld));
        glUniform3fv(uf_.cameraPosition, 1, glm::value_ptr(cam.position));
        glUniform3fv(uf_.ambient, 1, glm::value_ptr(params.ambient));
        glUniform1f(uf_.exposure, params.exposure);
        glUniform1i(uf_.displayOutput, params.displayOutput ? 1 : 0);
        glUniform1i(uf_.lightCount, static_cast<GLint>(lights_.size()));
        glActiveTexture(GL_TEXTURE0);
        glBindTexture(GL_TEXTURE_2D, lightTexture_.handle());
        glUniform1i(uf_.lights, 0);
        bindMedium(medium, uf_.hasMedium, uf_.extinction, uf_.airlight);
        drawGeometry();
        if (medium) lightVolumes_->drawBackground(params.displayOutput, params.exposure);
        glActiveTexture(GL_TEXTURE0);
        timer_.end();
        timer_.endFrame();
        stats_.clusters = 0;
        stats_.pairs = 0;
        stats_.lightGpuBytes = lightTexture_.gpuBytes();
        return;
    }

    const ClusterGrid* grid = &grid_;
    if (mode == ShadingMode::Clustered || mode == ShadingMode::Brute) {
        if (!haveGrid_ || !(builtView_ == view)) {
            grid_ = ClusterGrid::build(config_, view);
            haveGrid_ = true;
            if (grid_.coarsened() && !warnedCoarseGrid_) {
                warnedCoarseGrid_ = true;
                log::warn("the cluster grid asked for ({} tile rows, slice depth {}) exceeds {} clusters at {}x{}: built with {} px tiles "
                          "instead of {} ({} clusters; logged once)",
                          config_.tilesY, config_.sliceDepthScale, ClusterGrid::kMaxClusters, width, height, grid_.cascades().front().tilePx,
                          grid_.requestedTilePx(), grid_.clusterCount());
            }
            lightsDirty_ = true;
        }
    }
    if (mode == ShadingMode::Tiled) {
        const int tilePx = tilePx_ > 0 ? tilePx_ : (height + kTiledTileRows - 1) / kTiledTileRows;
        if (tiles_.clusterCount() == 0 || !(tiles_.view() == view) || tiles_.cascades().front().tilePx != tilePx) tiles_ = ClusterGrid::buildTiles(tilePx, view);
        grid = &tiles_;
        timer_.begin("DepthPrepass");
        depthPrepass(params, clipFromWorld, viewFromWorld, width, height);
        timer_.end();
    }

    // Tiled bounds change with every frame's depth; clustered lists only with lights, camera, viewport.
    const bool camMoved = std::memcmp(&builtViewFromWorld_, &viewFromWorld, sizeof(glm::mat4)) != 0;
    const bool rebuild = mode == ShadingMode::Tiled || lightsDirty_ || camMoved || builtFor_ != mode || !(builtView_ == view);
    if (rebuild) {
        timer_.begin("ClusterAssign");
        if (mode == ShadingMode::Clustered) {
            assigner_.assign(*grid, viewFromWorld, lights_, lists_);
        } else if (mode == ShadingMode::Tiled) {
            assigner_.assignTiles(*grid, tileMin_, tileMax_, viewFromWorld, lights_, lists_);
        } else {
            // Brute force measured through the clustered shader: every light in the global list.
            lists_.ranges.assign(grid->clusterCount(), ClusterRange{});
            lists_.indices.resize(lights_.size());
            std::iota(lists_.indices.begin(), lists_.indices.end(), 0u);
            lists_.globalCount = static_cast<uint32_t>(lights_.size());
        }
        timer_.begin("Upload");
        textures_.upload(lists_);
        timer_.end();
        builtFor_ = mode;
        builtView_ = view;
        builtViewFromWorld_ = viewFromWorld;
        lightsDirty_ = mode == ShadingMode::Tiled;
        stats_.assigned = true;
        const AssignStats& a = assigner_.stats();
        stats_.pairs = mode == ShadingMode::Brute ? 0 : a.pairs;
        stats_.droppedPairs = mode == ShadingMode::Brute ? 0 : a.droppedPairs;
        stats_.lightsInView = mode == ShadingMode::Brute ? static_cast<uint32_t>(lights_.size()) : a.lightsInView;
        stats_.threads = a.threads;
        stats_.clusters = grid->clusterCount();
        stats_.clusterCpuBytes = grid->cpuBytes() + a.cpuBytes;
    }
    stats_.clusterGpuBytes = textures_.gpuBytes();
    stats_.lightGpuBytes = lightTexture_.gpuBytes();

    const bool medium = updateAirlight(cam, clipFromWorld, output, width, height);
    glClearColor(0.0f, 0.0f, 0.0f, 1.0f);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    if (depthOnlyPass_) {
        // Each pixel's nearest depth first, so the forward pass runs the light loop once per pixel: the
        // fragment stage is what the frame costs (on a data-centre GPU it has a small share of the chip).
        timer_.begin("DepthOnly");
        glUseProgram(depthOnly_.handle());
        glUniformMatrix4fv(depthOnlyClipFromWorld_, 1, GL_FALSE, glm::value_ptr(clipFromWorld));
        glColorMask(GL_FALSE, GL_FALSE, GL_FALSE, GL_FALSE);
        drawGeometry();
        glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
        glDepthFunc(GL_EQUAL);
        glDepthMask(GL_FALSE);
    }
    timer_.begin("Forward");
    glUseProgram(clustered_.handle());
    glUniformMatrix4fv(uc_.clipFromWorld, 1, GL_FALSE, glm::value_ptr(clipFromWorld));
    glUniformMatrix4fv(uc_.viewFromWorld, 1, GL_FALSE, glm::value_ptr(viewFromWorld));
    setClusterUniforms(*grid, lists_.globalCount);
    glUniform3fv(uc_.cameraPosition, 1, glm::value_ptr(cam.position));
    glUniform3fv(uc_.ambient, 1, glm::value_ptr(params.ambient));
    glUniform1f(uc_.exposure, params.exposure);
    glUniform1i(uc_.displayOutput, params.displayOutput ? 1 : 0);
    glUniform1i(uc_.outputMode, output == OutputMode::Radiance ? 0 : (output == OutputMode::Heatmap ? 1 : 2));
    glUniform1f(uc_.heatmapMax, heatmapMax_);
    glActiveTexture(GL_TEXTURE0);
    glBindTexture(GL_TEXTURE_2D, lightTexture_.handle());
    glUniform1i(uc_.lights, 0);
    glActiveTexture(GL_TEXTURE1);
    glBindTexture(GL_TEXTURE_2D, textures_.ranges());
    glUniform1i(uc_.ranges, 1);
    glActiveTexture(GL_TEXTURE2);
    glBindTexture(GL_TEXTURE_2D, textures_.indices());
    glUniform1i(uc_.indices, 2);
    bindMedium(medium, uc_.hasMedium, uc_.extinction, uc_.airlight);
    drawGeometry();
    glDepthFunc(GL_LESS);
    glDepthMask(GL_TRUE);
    if (medium) lightVolumes_->drawBackground(params.displayOutput, params.exposure);
    glActiveTexture(GL_TEXTURE0);
    timer_.end();
    timer_.endFrame();
}

}  // namespace lw::gl
