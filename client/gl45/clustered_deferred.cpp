#include "client/gl45/clustered_deferred.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include <fmt/format.h>
#include <glm/gtc/type_ptr.hpp>

#include "client/gl/shader.h"
#include "shared/log.h"
#include "gl45_shaders_embedded.h"

namespace lw::gl45 {

namespace {

// BVH nodes are 32-wide (Paper IV §4.1: one warp tests the 32 children of a node); light_assign.comp
// keeps one 32-bit child mask per level, and 8 levels hold 32^8 lights, far past any light count here.
constexpr uint32_t kBranching = 32;
constexpr int kMaxLevels = 8;
// One light as four vec4, the layout of the ES client's light texture (client/gl/light_texture.h), so
// both paths read the same record: pos.xyz, range | dir.xyz, type | rgb, cosOuter | cosInner, minDistance.
struct PackedLight {
    float t[4][4];
};
static_assert(sizeof(PackedLight) == 64u, "std430 struct of four vec4 in light_bvh.comp / deferred_shade.comp");

PackedLight pack(const Light& l, float minDistance) {
    return PackedLight{{{l.position.x, l.position.y, l.position.z, l.rangeMeters},
                        {l.direction.x, l.direction.y, l.direction.z, float(l.type)},
                        {l.intensity.r, l.intensity.g, l.intensity.b, l.cosOuter},
                        {l.cosInner, minDistance, 0.0f, 0.0f}}};
}

struct Vertex {
    glm::vec3 position;
    glm::vec3 normal;
    glm::vec3 albedo;
};
static_assert(sizeof(Vertex) == 36u, "three tightly packed vec3 attributes");

uint32_t divUp(uint32_t a, uint32_t b) { return (a + b - 1) / b; }

// Inserts "#define NAME VALUE" after the #version line.
std::string withDefine(const char* source, const char* name, int value) {
    std::string text(source);
    const size_t eol = text.find('\n');
    text.insert(eol == std::string::npos ? text.size() : eol + 1, fmt::format("#define {} {}\n", name, value));
    return text;
}

// Grows `buffer` to at least `bytes` (x1.5 headroom so a frame-to-frame wobble does not reallocate).
void ensure(gl::Buffer& buffer, size_t& capacity, size_t bytes) {
    if (buffer && capacity >= bytes) return;
    capacity = std::max<size_t>(bytes + bytes / 2, 64);
    buffer = createBuffer(capacity);
}

void bindSsbo(GLuint binding, const gl::Buffer& buffer) { glBindBufferBase(GL_SHADER_STORAGE_BUFFER, binding, buffer.handle()); }

gl::Texture makeTexture(GLenum format, int width, int height) {
    GLuint name = 0;
    glCreateTextures(GL_TEXTURE_2D, 1, &name);
    glTextureStorage2D(name, 1, format, width, height);
    glTextureParameteri(name, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTextureParameteri(name, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    return gl::Texture(name);
}

std::vector<float> readTexture(const gl::Texture& texture, int width, int height) {
    std::vector<float> out(size_t(width) * size_t(height) * 4);
    glMemoryBarrier(GL_ALL_BARRIER_BITS);
    glGetTextureImage(texture.handle(), 0, GL_RGBA, GL_FLOAT, GLsizei(out.size() * sizeof(float)), out.data());
    return out;
}

template <class T>
std::vector<T> readBuffer(const gl::Buffer& buffer, size_t count, size_t firstElement = 0) {
    std::vector<T> out(count);
    glMemoryBarrier(GL_ALL_BARRIER_BITS);
    if (count != 0)
        glGetNamedBufferSubData(buffer.handle(), GLintptr(firstElement * sizeof(T)), GLsizeiptr(count * sizeof(T)), out.data());
    return out;
}

void set1u(const gl::Program& p, const char* name, uint32_t v) { glProgramUniform1ui(p.handle(), glGetUniformLocation(p.handle(), name), v); }
void set1i(const gl::Program& p, const char* name, int v) { glProgramUniform1i(p.handle(), glGetUniformLocation(p.handle(), name), v); }

}  // namespace

const char* toString(GpuShadingMode mode) {
    switch (mode) {
        case GpuShadingMode::Clustered: return "clustered";
        case GpuShadingMode::ClusteredForward: return "clustered-forward";
        case GpuShadingMode::Tiled: return "tiled";
        case GpuShadingMode::Brute: return "brute";
    }
    return "unknown";
}

GpuClusterGrid GpuClusterGrid::make(const GpuClusterConfig& config, const Camera& camera, int width, int height, bool tiled) {
    GpuClusterGrid g;
    g.width = width;
    g.height = height;
    g.tilePx = std::max(config.tilePx, 1);
    g.tilesX = int(divUp(uint32_t(width), uint32_t(g.tilePx)));
    g.tilesY = int(divUp(uint32_t(height), uint32_t(g.tilePx)));
    g.nearMeters = camera.nearMeters;
    g.farMeters = camera.farMeters;
    g.tanHalfY = std::tan(0.5f * camera.yfovRadians);
    g.tanHalfX = g.tanHalfY * float(width) / float(height);
    g.tiled = tiled;
    // Paper IV §4.1, eq. for near_k: slices as deep as a tile is wide at their depth.
    g.logSliceRatio = std::log(1.0f + 2.0f * g.tanHalfY * float(g.tilePx) / float(height));
    const float logRange = std::log(camera.farMeters / camera.nearMeters);
    g.slices = tiled ? 1 : std::clamp(int(std::ceil(logRange / g.logSliceRatio)), 1, std::max(config.maxSlices, 1));
    // With the cap in force, stretch the slices so the last one still ends at the far plane.
    if (!tiled && g.slices * g.logSliceRatio < logRange) g.logSliceRatio = logRange / float(g.slices);
    return g;
}

uint32_t GpuClusterGrid::clusterOf(int x, int y, float depth) const {
    int slice = 0;
    if (!tiled) {
        const float s = std::log(std::max(depth, nearMeters) / nearMeters) * (1.0f / logSliceRatio);
        slice = std::clamp(int(s), 0, slices - 1);
    }
    return uint32_t((slice * tilesY + y / tilePx) * tilesX + x / tilePx);
}

float GpuClusterGrid::sliceDepth(int slice) const { return nearMeters * std::exp(float(slice) * logSliceRatio); }

std::unique_ptr<ClusteredDeferredRenderer> ClusteredDeferredRenderer::create(const Scene& scene, std::string& error,
                                                                             const GpuClusterConfig& config) {
    std::unique_ptr<ClusteredDeferredRenderer> r(new ClusteredDeferredRenderer());
    r->config_ = config;
    PrimitivesOptions options;
    r->prims_ = GpuPrimitives::create(error, options);
    if (!r->prims_) return nullptr;
    r->gbuffer_ = gl::compileProgram(kShader_gbuffer_vert, kShader_gbuffer_frag, "gbuffer", error);
    if (!r->gbuffer_) return nullptr;
    r->forward_ = gl::compileProgram(kShader_gbuffer_vert, kShader_clustered_forward_frag, "clustered_forward", error);
    if (!r->forward_) return nullptr;
    struct Compute {
        gl::Program* program;
        std::string source;
        const char* name;
    };
    const Compute computes[] = {
        {&r->keys_, kShader_cluster_keys_comp, "cluster_keys.comp"},
        {&r->bounds_, kShader_cluster_bounds_comp, "cluster_bounds.comp"},
        {&r->bvhPrep_, withDefine(kShader_light_bvh_comp, "KERNEL", 0), "light_bvh.comp (PREP)"},
        {&r->bvhMorton_, withDefine(kShader_light_bvh_comp, "KERNEL", 1), "light_bvh.comp (MORTON)"},
        {&r->bvhGather_, withDefine(kShader_light_bvh_comp, "KERNEL", 2), "light_bvh.comp (GATHER)"},
        {&r->bvhNodes_, withDefine(kShader_light_bvh_comp, "KERNEL", 3), "light_bvh.comp (NODES)"},
        {&r->assign_, withDefine(kShader_light_assign_comp, "GROUP", config.groupTraversal ? 1 : 0), "light_assign.comp"},
        {&r->shade_, kShader_deferred_shade_comp, "deferred_shade.comp"},
    };
    for (const Compute& c : computes) {
        *c.program = gl::compileComputeProgram(c.source, c.name, error);
        if (!*c.program) return nullptr;
    }

    std::vector<Vertex> vertices;
    std::vector<uint32_t> indices;
    for (const auto& mesh : scene.meshes) {
        const uint32_t base = uint32_t(vertices.size());
        const glm::vec3 albedo = scene.materials[mesh.material].albedo;
        for (size_t i = 0; i < mesh.positions.size(); ++i) vertices.push_back({mesh.positions[i], mesh.normals[i], albedo});
        for (uint32_t idx : mesh.indices) indices.push_back(base + idx);
    }
    GLuint vao = 0;
    glCreateVertexArrays(1, &vao);
    r->vao_ = gl::VertexArray(vao);
    r->vertices_ = createBuffer(vertices.size() * sizeof(Vertex));
    r->indices_ = createBuffer(indices.size() * sizeof(uint32_t));
    if (!vertices.empty()) glNamedBufferSubData(r->vertices_.handle(), 0, GLsizeiptr(vertices.size() * sizeof(Vertex)), vertices.data());
    if (!indices.empty()) glNamedBufferSubData(r->indices_.handle(), 0, GLsizeiptr(indices.size() * sizeof(uint32_t)), indices.data());
    glVertexArrayVertexBuffer(vao, 0, r->vertices_.handle(), 0, sizeof(Vertex));
    glVertexArrayElementBuffer(vao, r->indices_.handle());
    for (GLuint a = 0; a < 3; ++a) {
        glEnableVertexArrayAttrib(vao, a);
        glVertexArrayAttribFormat(vao, a, 3, GL_FLOAT, GL_FALSE, GLuint(a * sizeof(glm::vec3)));
        glVertexArrayAttribBinding(vao, a, 0);
    }
    r->indexCount_ = int(indices.size());
    // The same 1/d^2 clamps as the ES renderers (client/gl/forward_renderer.cpp), so images compare.
    r->primaryMinDistance_ = 1e-4f * scene.bounds.diagonal();
    r->vplMinDistance_ = 0.01f * scene.bounds.diagonal();
    r->sceneBox_ = createBuffer(6 * sizeof(uint32_t));
    r->readback_ = createBuffer(16, true);
    r->setLights({});
    return r;
}

ClusteredDeferredRenderer::~ClusteredDeferredRenderer() = default;

float ClusteredDeferredRenderer::minDistanceFor(const Light& light) const {
    return light.type == LightType::Vpl ? vplMinDistance_ : primaryMinDistance_;
}

void ClusteredDeferredRenderer::setLights(const std::vector<Light>& lights) {
    lights_ = lights;
    localIndex_.clear();
    globalIndex_.clear();
    std::vector<PackedLight> packed(std::max<size_t>(lights.size(), 1));
    for (size_t i = 0; i < lights.size(); ++i) {
        packed[i] = pack(lights[i], minDistanceFor(lights[i]));
        (lights[i].isLocal() ? localIndex_ : globalIndex_).push_back(uint32_t(i));
    }
    lightBufferBytes_ = packed.size() * sizeof(PackedLight);
    lightBuffer_ = createBuffer(lightBufferBytes_);
    glNamedBufferSubData(lightBuffer_.handle(), 0, GLsizeiptr(lightBufferBytes_), packed.data());
    auto uploadIndices = [](gl::Buffer& buffer, const std::vector<uint32_t>& v) {
        buffer = createBuffer(std::max<size_t>(v.size(), 1) * sizeof(uint32_t));
        if (!v.empty()) glNamedBufferSubData(buffer.handle(), 0, GLsizeiptr(v.size() * sizeof(uint32_t)), v.data());
    };
    uploadIndices(localIndexBuffer_, localIndex_);
    uploadIndices(globalIndexBuffer_, globalIndex_);

    const uint32_t n = uint32_t(localIndex_.size());
    ensure(spheres_, sphereCapacity_, size_t(std::max(n, 1u)) * sizeof(glm::vec4));
    sortedSpheres_ = createBuffer(sphereCapacity_);
    mortonKeys_ = createBuffer(sphereCapacity_ / 4);
    mortonValues_ = createBuffer(sphereCapacity_ / 4);
    // Level sizes follow from n alone, so the build needs no read-back.
    levelOffset_.clear();
    levelCount_.clear();
    uint32_t count = n, offset = 0;
    while (count > 0) {
        count = divUp(count, kBranching);
        levelOffset_.push_back(offset);
        levelCount_.push_back(count);
        offset += count;
        if (count == 1) break;
    }
    if (levelCount_.size() > size_t(kMaxLevels)) log::error("light BVH: {} levels for {} lights exceed {}", levelCount_.size(), n, kMaxLevels);
    ensure(nodes_, nodeCapacity_, size_t(std::max(offset, 1u)) * sizeof(GpuBox));
}

bool ClusteredDeferredRenderer::ensureTargets(int width, int height, std::string& error) {
    if (fbo_ && width == width_ && height == height_) return true;
    width_ = width;
    height_ = height;
    gPosition_ = makeTexture(GL_RGBA32F, width, height);
    gNormal_ = makeTexture(GL_RGBA32F, width, height);
    gAlbedo_ = makeTexture(GL_RGBA32F, width, height);
    output_ = makeTexture(GL_RGBA32F, width, height);
    GLuint rb = 0;
    glCreateRenderbuffers(1, &rb);
    depth_ = gl::Renderbuffer(rb);
    glNamedRenderbufferStorage(rb, GL_DEPTH_COMPONENT32F, width, height);
    GLuint fb = 0;
    glCreateFramebuffers(1, &fb);
    fbo_ = gl::Framebuffer(fb);
    glNamedFramebufferTexture(fb, GL_COLOR_ATTACHMENT0, gPosition_.handle(), 0);
    glNamedFramebufferTexture(fb, GL_COLOR_ATTACHMENT1, gNormal_.handle(), 0);
    glNamedFramebufferTexture(fb, GL_COLOR_ATTACHMENT2, gAlbedo_.handle(), 0);
    glNamedFramebufferRenderbuffer(fb, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, rb);
    const GLenum draw[3] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1, GL_COLOR_ATTACHMENT2};
    glNamedFramebufferDrawBuffers(fb, 3, draw);
    const GLenum status = glCheckNamedFramebufferStatus(fb, GL_FRAMEBUFFER);
    if (status != GL_FRAMEBUFFER_COMPLETE) {
        error = "G-buffer framebuffer incomplete: status 0x" + std::to_string(status);
        fbo_.reset();
        return false;
    }
    GLuint ffb = 0;
    glCreateFramebuffers(1, &ffb);
    forwardFbo_ = gl::Framebuffer(ffb);
    glNamedFramebufferTexture(ffb, GL_COLOR_ATTACHMENT0, output_.handle(), 0);
    glNamedFramebufferRenderbuffer(ffb, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, rb);
    if (glCheckNamedFramebufferStatus(ffb, GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
        error = "forward framebuffer incomplete";
        fbo_.reset();
        return false;
    }
    pixelClusters_ = createBuffer(size_t(width) * size_t(height) * sizeof(uint32_t));
    const uint32_t groups = divUp(uint32_t(width), 8) * divUp(uint32_t(height), 8);
    countBufferBytes_ = size_t(groups) * 3 * sizeof(uint32_t);
    countBuffer_ = createBuffer(countBufferBytes_);
    return true;
}

void ClusteredDeferredRenderer::buildBvh(const glm::mat4& viewFromWorld) {
    const uint32_t n = uint32_t(localIndex_.size());
    if (n == 0) return;
    // PREP: view spheres and the bounds of their centres (reduction per workgroup, then atomics).
    const uint32_t init[6] = {0xffffffffu, 0xffffffffu, 0xffffffffu, 0u, 0u, 0u};
    glNamedBufferSubData(sceneBox_.handle(), 0, sizeof(init), init);
    bindSsbo(0, lightBuffer_);
    bindSsbo(1, localIndexBuffer_);
    bindSsbo(2, spheres_);
    bindSsbo(3, sceneBox_);
    bindSsbo(4, mortonKeys_);
    bindSsbo(5, mortonValues_);
    bindSsbo(6, sortedSpheres_);
    bindSsbo(7, nodes_);
    for (const gl::Program* p : {&bvhPrep_, &bvhMorton_, &bvhGather_}) {
        set1u(*p, "uCount", n);
        glProgramUniformMatrix4fv(p->handle(), glGetUniformLocation(p->handle(), "uViewFromWorld"), 1, GL_FALSE,
                                  glm::value_ptr(viewFromWorld));
    }
    glUseProgram(bvhPrep_.handle());
    glDispatchCompute(divUp(n, 256), 1, 1);
    glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);
    glUseProgram(bvhMorton_.handle());
    glDispatchCompute(divUp(n, 256), 1, 1);
    glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);
    // Morton order (Paper IV §4.1): 10 bits per axis, so 30 key bits need sorting.
    prims_->radixSort(mortonKeys_, &mortonValues_, n, 30);
    bindSsbo(2, spheres_);
    bindSsbo(5, mortonValues_);
    bindSsbo(6, sortedSpheres_);
    bindSsbo(7, nodes_);
    glUseProgram(bvhGather_.handle());
    glDispatchCompute(divUp(n, 256), 1, 1);
    glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);
    glUseProgram(bvhNodes_.handle());
    for (size_t level = 0; level < levelCount_.size(); ++level) {
        set1u(bvhNodes_, "uCount", levelCount_[level]);
        set1u(bvhNodes_, "uChildCount", level == 0 ? n : levelCount_[level - 1]);
        set1u(bvhNodes_, "uChildOffset", level == 0 ? 0u : levelOffset_[level - 1]);
        set1u(bvhNodes_, "uParentOffset", levelOffset_[level]);
        set1i(bvhNodes_, "uChildSpheres", level == 0 ? 1 : 0);
        glDispatchCompute(divUp(levelCount_[level], 256), 1, 1);
        glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);
    }
}

void ClusteredDeferredRenderer::clusterAndAssign() {
    const GpuClusterGrid& g = grid_;
    const uint32_t clusters = g.clusterCount();
    // Dense arrays over the whole grid: 4-5 u32 a cluster, 10 MiB for the ~460k clusters of 1080p with
    // 32-px tiles (Paper IV's page table would bound this for much finer grids; not needed here).
    if (denseCapacity_ < size_t(clusters) * 4 || !clusterIds_) {
        ensure(clusterBits_, denseCapacity_, size_t(clusters) * 4);
        const size_t cap = denseCapacity_;
        clusterIds_ = createBuffer(cap);
        activeIndex_ = createBuffer(cap);
        clusterZ_ = createBuffer(cap * 2);
        std::vector<uint32_t> ids(cap / 4);
        std::iota(ids.begin(), ids.end(), 0u);
        glNamedBufferSubData(clusterIds_.handle(), 0, GLsizeiptr(cap), ids.data());
    }
    // The compaction's output must hold every cluster (gpu_primitives' contract); what follows it only
    // ever holds active clusters, of which there are no more than samples.
    if (activeIdsCapacity_ < size_t(clusters) * 4 || !active_) ensure(active_, activeIdsCapacity_, size_t(clusters) * 4);
    const uint32_t maxActive = std::min<uint32_t>(clusters, uint32_t(g.width) * uint32_t(g.height));
    if (activeCapacity_ < size_t(maxActive) * 4 || !counts_) {
        ensure(counts_, activeCapacity_, size_t(maxActive) * 4);
        boundsBuf_ = createBuffer(activeCapacity_ / 4 * sizeof(GpuBox));
        offsets_ = createBuffer(activeCapacity_);
    }

    // Keys: §5.1's bits (and tiled mode's depth range) per sample.
    timer_.begin("Keys");
    const uint32_t zero = 0, zInit[2] = {0x7f7fffffu, 0u};
    glClearNamedBufferSubData(clusterBits_.handle(), GL_R32UI, 0, GLsizeiptr(clusters) * 4, GL_RED_INTEGER, GL_UNSIGNED_INT, &zero);
    if (g.tiled)
        glClearNamedBufferSubData(clusterZ_.handle(), GL_RG32UI, 0, GLsizeiptr(clusters) * 8, GL_RG_INTEGER, GL_UNSIGNED_INT, zInit);
    glUseProgram(keys_.handle());
    glBindTextureUnit(0, gPosition_.handle());
    bindSsbo(0, clusterBits_);
    bindSsbo(1, clusterZ_);
    bindSsbo(2, pixelClusters_);
    glUniform2i(glGetUniformLocation(keys_.handle(), "uSize"), g.width, g.height);
    glUniform1i(glGetUniformLocation(keys_.handle(), "uTilePx"), g.tilePx);
    glUniform3i(glGetUniformLocation(keys_.handle(), "uGrid"), g.tilesX, g.tilesY, g.slices);
    glUniform1f(glGetUniformLocation(keys_.handle(), "uNear"), g.nearMeters);
    glUniform1f(glGetUniformLocation(keys_.handle(), "uInvLogSliceRatio"), 1.0f / g.logSliceRatio);
    glUniform1i(glGetUniformLocation(keys_.handle(), "uTiled"), g.tiled ? 1 : 0);
    glDispatchCompute(divUp(uint32_t(g.width), 8), divUp(uint32_t(g.height), 8), 1);
    glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);

    // Compact: the ids of the clusters whose word is non-zero, in increasing order. The count goes to a small buffer and is read after the pass is closed, so the read-back's round
    // trip (GPU idle while the CPU waits) is in no pass's GPU time; wall time shows it.
    timer_.begin("Compact");
    prims_->compact(clusterIds_, active_, clusters, &clusterBits_, readback_, 0);
    timer_.end();
    uint32_t activeCount = 0;
    glGetNamedBufferSubData(readback_.handle(), 0, 4, &activeCount);
    stats_.clusters = clusters;
    stats_.activeClusters = activeCount;

    timer_.begin("Bounds");
    glUseProgram(bounds_.handle());
    bindSsbo(0, clusterBits_);
    bindSsbo(1, clusterZ_);
    bindSsbo(2, active_);
    bindSsbo(3, activeIndex_);
    bindSsbo(4, boundsBuf_);
    glUniform1ui(glGetUniformLocation(bounds_.handle(), "uActiveCount"), activeCount);
    glUniform2i(glGetUniformLocation(bounds_.handle(), "uSize"), g.width, g.height);
    glUniform1i(glGetUniformLocation(bounds_.handle(), "uTilePx"), g.tilePx);
    glUniform3i(glGetUniformLocation(bounds_.handle(), "uGrid"), g.tilesX, g.tilesY, g.slices);
    glUniform1f(glGetUniformLocation(bounds_.handle(), "uNear"), g.nearMeters);
    glUniform1f(glGetUniformLocation(bounds_.handle(), "uLogSliceRatio"), g.logSliceRatio);
    glUniform2f(glGetUniformLocation(bounds_.handle(), "uTanHalf"), g.tanHalfX, g.tanHalfY);
    glUniform1i(glGetUniformLocation(bounds_.handle(), "uTiled"), g.tiled ? 1 : 0);
    if (activeCount > 0) glDispatchCompute(divUp(activeCount, 64), 1, 1);
    glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);

    // Assign: count, scan, fill.
    timer_.begin("AssignCount");
    const uint32_t n = uint32_t(localIndex_.size());
    glUseProgram(assign_.handle());
    bindSsbo(0, boundsBuf_);
    bindSsbo(1, nodes_);
    bindSsbo(2, sortedSpheres_);
    bindSsbo(3, mortonValues_);
    bindSsbo(4, localIndexBuffer_);
    bindSsbo(5, counts_);
    bindSsbo(6, offsets_);
    const GLuint a = assign_.handle();
    glUniform1ui(glGetUniformLocation(a, "uActiveCount"), activeCount);
    glUniform1ui(glGetUniformLocation(a, "uLightCount"), n);
    glUniform1i(glGetUniformLocation(a, "uLevels"), int(levelCount_.size()));
    if (!levelCount_.empty()) {
        glUniform1uiv(glGetUniformLocation(a, "uLevelOffset"), GLsizei(levelOffset_.size()), levelOffset_.data());
        glUniform1uiv(glGetUniformLocation(a, "uLevelCount"), GLsizei(levelCount_.size()), levelCount_.data());
    }
    glUniform1i(glGetUniformLocation(a, "uFill"), 0);
    ensure(lists_, listCapacity_, 4);
    bindSsbo(7, lists_);
    dispatchAssign(activeCount);
    uint64_t pairs = 0;
    if (activeCount > 0) {
        prims_->exclusiveScan(counts_, offsets_, activeCount);
        glCopyNamedBufferSubData(offsets_.handle(), readback_.handle(), GLintptr(activeCount - 1) * 4, 0, 4);
        glCopyNamedBufferSubData(counts_.handle(), readback_.handle(), GLintptr(activeCount - 1) * 4, 4, 4);
    }
    timer_.end();
    if (activeCount > 0) {
        uint32_t last[2] = {0, 0};
        glGetNamedBufferSubData(readback_.handle(), 0, 8, last);
        pairs = uint64_t(last[0]) + last[1];
    }
    stats_.pairs = pairs;
    if (pairs > 0xffffffffull) log::error("light assignment: {} light-cluster pairs overflow the 32-bit list offsets", pairs);
    ensure(lists_, listCapacity_, size_t(std::max<uint64_t>(pairs, 1)) * 4);
    timer_.begin("AssignFill");
    glUseProgram(assign_.handle());
    bindSsbo(0, boundsBuf_);
    bindSsbo(1, nodes_);
    bindSsbo(2, sortedSpheres_);
    bindSsbo(3, mortonValues_);
    bindSsbo(4, localIndexBuffer_);
    bindSsbo(5, counts_);
    bindSsbo(6, offsets_);
    bindSsbo(7, lists_);
    glUniform1i(glGetUniformLocation(a, "uFill"), 1);
    if (n > 0) dispatchAssign(activeCount);
}

void ClusteredDeferredRenderer::dispatchAssign(uint32_t activeCount) {
    if (activeCount == 0) return;
    if (config_.groupTraversal) {
        // One workgroup per cluster; GL guarantees 65535 workgroups per dimension, so fold into y.
        const uint32_t x = std::min(activeCount, 65535u);
        glDispatchCompute(x, divUp(activeCount, x), 1);
    } else {
        glDispatchCompute(divUp(activeCount, 64), 1, 1);
    }
    glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);
}

void ClusteredDeferredRenderer::shade(const GpuFrameParams& params, bool counting) {
    const GLuint s = shade_.handle();
    glUseProgram(s);
    glBindTextureUnit(0, gPosition_.handle());
    glBindTextureUnit(1, gNormal_.handle());
    glBindTextureUnit(2, gAlbedo_.handle());
    glBindImageTexture(0, output_.handle(), 0, GL_FALSE, 0, GL_WRITE_ONLY, GL_RGBA32F);
    bindSsbo(0, lightBuffer_);
    bindSsbo(1, globalIndexBuffer_);
    const bool brute = lastMode_ == GpuShadingMode::Brute;
    // Brute force binds the light buffer where the lists would go: the shader never reads them then.
    bindSsbo(2, brute ? lightBuffer_ : pixelClusters_);
    bindSsbo(3, brute ? lightBuffer_ : activeIndex_);
    bindSsbo(4, brute ? lightBuffer_ : counts_);
    bindSsbo(5, brute ? lightBuffer_ : offsets_);
    bindSsbo(6, brute ? lightBuffer_ : lists_);
    bindSsbo(7, countBuffer_);
    glUniform2i(glGetUniformLocation(s, "uSize"), width_, height_);
    glUniform1ui(glGetUniformLocation(s, "uLightCount"), uint32_t(lights_.size()));
    glUniform1ui(glGetUniformLocation(s, "uGlobalCount"), uint32_t(globalIndex_.size()));
    glUniform1i(glGetUniformLocation(s, "uBrute"), brute ? 1 : 0);
    glUniform1i(glGetUniformLocation(s, "uCounting"), counting ? 1 : 0);
    glUniform3fv(glGetUniformLocation(s, "uAmbient"), 1, glm::value_ptr(params.ambient));
    glDispatchCompute(divUp(uint32_t(width_), 8), divUp(uint32_t(height_), 8), 1);
    glMemoryBarrier(GL_SHADER_IMAGE_ACCESS_BARRIER_BIT | GL_TEXTURE_UPDATE_BARRIER_BIT | GL_SHADER_STORAGE_BARRIER_BIT |
                    GL_BUFFER_UPDATE_BARRIER_BIT);
}

void ClusteredDeferredRenderer::forward(const GpuFrameParams& params, const glm::mat4& clipFromWorld) {
    glBindFramebuffer(GL_FRAMEBUFFER, forwardFbo_.handle());
    glViewport(0, 0, width_, height_);
    const float zero4[4] = {0, 0, 0, 0};
    glClearNamedFramebufferfv(forwardFbo_.handle(), GL_COLOR, 0, zero4);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_EQUAL);
    glDepthMask(GL_FALSE);
    const GLuint f = forward_.handle();
    glUseProgram(f);
    bindSsbo(0, lightBuffer_);
    bindSsbo(1, globalIndexBuffer_);
    bindSsbo(2, pixelClusters_);
    bindSsbo(3, activeIndex_);
    bindSsbo(4, counts_);
    bindSsbo(5, offsets_);
    bindSsbo(6, lists_);
    glUniformMatrix4fv(glGetUniformLocation(f, "uClipFromWorld"), 1, GL_FALSE, glm::value_ptr(clipFromWorld));
    glUniform1i(glGetUniformLocation(f, "uWidth"), width_);
    glUniform1ui(glGetUniformLocation(f, "uGlobalCount"), uint32_t(globalIndex_.size()));
    glUniform3fv(glGetUniformLocation(f, "uAmbient"), 1, glm::value_ptr(params.ambient));
    glUniform3fv(glGetUniformLocation(f, "uCameraPosition"), 1, glm::value_ptr(params.camera.position));
    glBindVertexArray(vao_.handle());
    glDrawElements(GL_TRIANGLES, indexCount_, GL_UNSIGNED_INT, nullptr);
    glBindVertexArray(0);
    glDepthMask(GL_TRUE);
    glDepthFunc(GL_LESS);
    glDisable(GL_DEPTH_TEST);
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    glMemoryBarrier(GL_TEXTURE_UPDATE_BARRIER_BIT | GL_FRAMEBUFFER_BARRIER_BIT);
}

void ClusteredDeferredRenderer::render(const GpuFrameParams& params, GpuShadingMode mode, int width, int height) {
    std::string error;
    if (!ensureTargets(width, height, error)) {
        log::error("gl45 clustered deferred: {}", error);
        return;
    }
    lastMode_ = mode;
    lastParams_ = params;
    const Camera& cam = params.camera;
    const glm::mat4 viewFromWorld = cam.viewFromWorld();
    const glm::mat4 clipFromWorld = cam.clipFromView(float(width) / float(height)) * viewFromWorld;
    stats_ = {};
    stats_.localLights = uint32_t(localIndex_.size());
    stats_.globalLights = uint32_t(globalIndex_.size());
    stats_.bvhLevels = uint32_t(levelCount_.size());
    stats_.bvhNodes = levelCount_.empty() ? 0 : levelOffset_.back() + levelCount_.back();

    timer_.begin("GBuffer");
    glBindFramebuffer(GL_FRAMEBUFFER, fbo_.handle());
    glViewport(0, 0, width, height);
    const float zero4[4] = {0, 0, 0, 0};
    for (int i = 0; i < 3; ++i) glClearNamedFramebufferfv(fbo_.handle(), GL_COLOR, i, zero4);
    const float one = 1.0f;
    glClearNamedFramebufferfv(fbo_.handle(), GL_DEPTH, 0, &one);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glUseProgram(gbuffer_.handle());
    const GLuint gp = gbuffer_.handle();
    glUniformMatrix4fv(glGetUniformLocation(gp, "uClipFromWorld"), 1, GL_FALSE, glm::value_ptr(clipFromWorld));
    glUniformMatrix4fv(glGetUniformLocation(gp, "uViewFromWorld"), 1, GL_FALSE, glm::value_ptr(viewFromWorld));
    glUniform3fv(glGetUniformLocation(gp, "uCameraPosition"), 1, glm::value_ptr(cam.position));
    glBindVertexArray(vao_.handle());
    glDrawElements(GL_TRIANGLES, indexCount_, GL_UNSIGNED_INT, nullptr);
    glBindVertexArray(0);
    glDisable(GL_DEPTH_TEST);
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    glMemoryBarrier(GL_TEXTURE_FETCH_BARRIER_BIT);

    if (mode != GpuShadingMode::Brute) {
        timer_.begin("LightBvh");
        buildBvh(viewFromWorld);
        grid_ = GpuClusterGrid::make(config_, cam, width, height, mode == GpuShadingMode::Tiled);
        clusterAndAssign();
    }
    if (mode == GpuShadingMode::ClusteredForward) {
        timer_.begin("Forward");
        forward(params, clipFromWorld);
    } else {
        timer_.begin("Shade");
        shade(params, false);
    }
    timer_.end();
    timer_.endFrame();
}

GpuLightingCounts ClusteredDeferredRenderer::countLighting() {
    GpuLightingCounts c;
    if (!fbo_) return c;
    shade(lastParams_, true);
    const std::vector<uint32_t> v = readBuffer<uint32_t>(countBuffer_, countBufferBytes_ / 4);
    for (size_t i = 0; i + 2 < v.size(); i += 3) {
        c.samples += v[i];
        c.evaluated += v[i + 1];
        c.exact += v[i + 2];
    }
    return c;
}

GpuMemory ClusteredDeferredRenderer::memory() const {
    GpuMemory m;
    m.lightBytes = lightBufferBytes_ + sphereCapacity_ * 2 + sphereCapacity_ / 2 + (localIndex_.size() + globalIndex_.size()) * 4;
    m.bvhBytes = nodeCapacity_;
    // Dense: bits, ids, active index (4 B each), z range (8 B), compaction output; compact: box (32 B),
    // count, offset.
    m.clusterBytes = denseCapacity_ * 5 + activeIdsCapacity_ + activeCapacity_ * (8 + 1 + 1);
    m.listBytes = listCapacity_;
    m.gbufferBytes = size_t(width_) * size_t(height_) * (16 + 16 + 16 + 16 + 4 + 4);
    m.primitivesTempBytes = prims_ ? prims_->allocatedBytes() : 0;
    return m;
}

std::vector<float> ClusteredDeferredRenderer::readImage() const { return readTexture(output_, width_, height_); }
std::vector<float> ClusteredDeferredRenderer::readPositionDepth() const { return readTexture(gPosition_, width_, height_); }
std::vector<float> ClusteredDeferredRenderer::readNormals() const { return readTexture(gNormal_, width_, height_); }
std::vector<float> ClusteredDeferredRenderer::readAlbedo() const { return readTexture(gAlbedo_, width_, height_); }
std::vector<uint32_t> ClusteredDeferredRenderer::readPixelClusters() const {
    return readBuffer<uint32_t>(pixelClusters_, size_t(width_) * size_t(height_));
}
std::vector<uint32_t> ClusteredDeferredRenderer::readActiveClusters() const { return readBuffer<uint32_t>(active_, stats_.activeClusters); }
std::vector<GpuBox> ClusteredDeferredRenderer::readBounds() const { return readBuffer<GpuBox>(boundsBuf_, stats_.activeClusters); }
std::vector<glm::vec4> ClusteredDeferredRenderer::readViewSpheres() const { return readBuffer<glm::vec4>(spheres_, localIndex_.size()); }

std::vector<std::vector<uint32_t>> ClusteredDeferredRenderer::readLists() const {
    const uint32_t m = stats_.activeClusters;
    const std::vector<uint32_t> counts = readBuffer<uint32_t>(counts_, m);
    const std::vector<uint32_t> offsets = readBuffer<uint32_t>(offsets_, m);
    const std::vector<uint32_t> lists = readBuffer<uint32_t>(lists_, size_t(stats_.pairs));
    std::vector<std::vector<uint32_t>> out(m);
    for (uint32_t i = 0; i < m; ++i) out[i].assign(lists.begin() + offsets[i], lists.begin() + offsets[i] + counts[i]);
    return out;
}

}  // namespace lw::gl45
