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

// The frame's GPU-side figures (cluster_dispatch.comp's FrameInfo): u32 words; the three dispatch
// sizes are glDispatchComputeIndirect's (x, y, z) records, 4-byte aligned as GL requires.
constexpr uint32_t kInfoActive = 0;       // active clusters (the compaction's count)
constexpr uint32_t kInfoPairs = 1;        // list need: offsets[last] + counts[last] after the scan
constexpr uint32_t kInfoOverflow = 2;     // non-zero: AssignFill clamped a list to the capacity
constexpr uint32_t kInfoTestsLow = 3;     // AssignCount's traversal tests, 64-bit
constexpr uint32_t kInfoTestsHigh = 4;
constexpr uint32_t kInfoBoundsArgs = 5;   // 64 clusters a workgroup
constexpr uint32_t kInfoAssignArgs = 8;   // a workgroup per cluster (group) or 64 a workgroup (thread)
constexpr uint32_t kInfoPageArgs = 11;    // a workgroup per flagged page
constexpr uint32_t kInfoActivePages = 14; // the page compaction's count
constexpr uint32_t kInfoWords = 16;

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

// A vertex array of `Vertex` records (position, normal, albedo) and 32-bit indices.
gl::VertexArray makeVertexArray(const std::vector<Vertex>& vertices, const std::vector<uint32_t>& indices, gl::Buffer& vertexBuffer,
                                gl::Buffer& indexBuffer) {
    GLuint vao = 0;
    glCreateVertexArrays(1, &vao);
    vertexBuffer = createBuffer(std::max<size_t>(vertices.size(), 1) * sizeof(Vertex));
    indexBuffer = createBuffer(std::max<size_t>(indices.size(), 1) * sizeof(uint32_t));
    if (!vertices.empty()) glNamedBufferSubData(vertexBuffer.handle(), 0, GLsizeiptr(vertices.size() * sizeof(Vertex)), vertices.data());
    if (!indices.empty()) glNamedBufferSubData(indexBuffer.handle(), 0, GLsizeiptr(indices.size() * sizeof(uint32_t)), indices.data());
    glVertexArrayVertexBuffer(vao, 0, vertexBuffer.handle(), 0, sizeof(Vertex));
    glVertexArrayElementBuffer(vao, indexBuffer.handle());
    for (GLuint a = 0; a < 3; ++a) {
        glEnableVertexArrayAttrib(vao, a);
        glVertexArrayAttribFormat(vao, a, 3, GL_FLOAT, GL_FALSE, GLuint(a * sizeof(glm::vec3)));
        glVertexArrayAttribBinding(vao, a, 0);
    }
    return gl::VertexArray(vao);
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
    g.normalGrid = tiled ? 0 : std::max(config.normalGrid, 0);
    g.normalCells = g.normalGrid > 0 ? 6 * g.normalGrid * g.normalGrid : 1;
    return g;
}

uint32_t GpuClusterGrid::normalCellOf(glm::vec3 n) const {
    if (normalGrid <= 0) return 0;
    // The cube face of the largest component (ties to the lower axis, as cluster_keys.comp), then the
    // cell of the other two components divided by it, which lie in [-1, 1].
    const glm::vec3 a = glm::abs(n);
    const int axis = a.x >= a.y && a.x >= a.z ? 0 : a.y >= a.z ? 1 : 2;
    const float major = std::max(a[axis], 1e-30f);
    const int face = 2 * axis + (n[axis] < 0.0f ? 1 : 0);
    const float u = n[(axis + 1) % 3] / major, v = n[(axis + 2) % 3] / major;
    const int iu = std::clamp(int((u + 1.0f) * 0.5f * float(normalGrid)), 0, normalGrid - 1);
    const int iv = std::clamp(int((v + 1.0f) * 0.5f * float(normalGrid)), 0, normalGrid - 1);
    return uint32_t((face * normalGrid + iv) * normalGrid + iu);
}

glm::vec4 GpuClusterGrid::normalCone(uint32_t cell) const {
    if (normalGrid <= 0) return glm::vec4(0, 0, 1, 3.14159265f);
    const int n = normalGrid;
    const int face = int(cell) / (n * n), iv = (int(cell) / n) % n, iu = int(cell) % n;
    const int axis = face / 2;
    const float sign = face % 2 == 0 ? 1.0f : -1.0f;
    auto direction = [&](float u, float v) {
        glm::vec3 d;
        d[axis] = sign;
        d[(axis + 1) % 3] = u;
        d[(axis + 2) % 3] = v;
        return glm::normalize(d);
    };
    const float u0 = -1.0f + 2.0f * float(iu) / float(n), u1 = -1.0f + 2.0f * float(iu + 1) / float(n);
    const float v0 = -1.0f + 2.0f * float(iv) / float(n), v1 = -1.0f + 2.0f * float(iv + 1) / float(n);
    const glm::vec3 axisDir = direction(0.5f * (u0 + u1), 0.5f * (v0 + v1));
    float half = 0.0f;
    for (const glm::vec2 c : {glm::vec2(u0, v0), glm::vec2(u1, v0), glm::vec2(u0, v1), glm::vec2(u1, v1)})
        half = std::max(half, std::acos(std::clamp(glm::dot(axisDir, direction(c.x, c.y)), -1.0f, 1.0f)));
    // A little slack for the float error of the key's division and of acos.
    return glm::vec4(axisDir, half + 1e-3f);
}

uint32_t GpuClusterGrid::clusterOf(int x, int y, float depth, glm::vec3 viewNormal) const {
    int slice = 0;
    if (!tiled) {
        const float s = std::log(std::max(depth, nearMeters) / nearMeters) * (1.0f / logSliceRatio);
        slice = std::clamp(int(s), 0, slices - 1);
    }
    const uint32_t spatial = uint32_t((slice * tilesY + y / tilePx) * tilesX + x / tilePx);
    return spatial * uint32_t(normalCells) + normalCellOf(viewNormal);
}

float GpuClusterGrid::sliceDepth(int slice) const { return nearMeters * std::exp(float(slice) * logSliceRatio); }

std::unique_ptr<ClusteredDeferredRenderer> ClusteredDeferredRenderer::create(const Scene& scene, std::string& error,
                                                                             const GpuClusterConfig& config,
                                                                             const GpuTransparency& transparency) {
    std::unique_ptr<ClusteredDeferredRenderer> r(new ClusteredDeferredRenderer());
    r->config_ = config;
    PrimitivesOptions options;
    r->prims_ = GpuPrimitives::create(error, options);
    if (!r->prims_) return nullptr;
    r->gbuffer_ = gl::compileProgram(kShader_gbuffer_vert, kShader_gbuffer_frag, "gbuffer", error);
    if (!r->gbuffer_) return nullptr;
    r->depthPrepass_ = gl::compileProgram(kShader_gbuffer_vert, kShader_depth_prepass_frag, "depth_prepass", error);
    if (!r->depthPrepass_) return nullptr;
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
        {&r->dispatchArgs_, withDefine(kShader_cluster_dispatch_comp, "KERNEL", 0), "cluster_dispatch.comp (ARGS)"},
        {&r->dispatchTotal_, withDefine(kShader_cluster_dispatch_comp, "KERNEL", 1), "cluster_dispatch.comp (TOTAL)"},
        {&r->pageArgs_, withDefine(kShader_cluster_dispatch_comp, "KERNEL", 2), "cluster_dispatch.comp (PAGES)"},
        {&r->pageExpand_, kShader_cluster_pages_comp, "cluster_pages.comp"},
        {&r->coneSupport_, kShader_cone_support_comp, "cone_support.comp"},
    };
    for (const Compute& c : computes) {
        *c.program = gl::compileComputeProgram(c.source, c.name, error);
        if (!*c.program) return nullptr;
    }

    std::vector<bool> transparent(scene.meshes.size(), false);
    for (uint32_t m : transparency.meshes) {
        if (m >= scene.meshes.size()) {
            error = fmt::format("transparent mesh {} does not exist (the scene has {} meshes)", m, scene.meshes.size());
            return nullptr;
        }
        transparent[m] = true;
    }
    std::vector<Vertex> vertices, transparentVertices;
    std::vector<uint32_t> indices, transparentIndices;
    for (size_t m = 0; m < scene.meshes.size(); ++m) {
        const Mesh& mesh = scene.meshes[m];
        std::vector<Vertex>& vs = transparent[m] ? transparentVertices : vertices;
        std::vector<uint32_t>& is = transparent[m] ? transparentIndices : indices;
        const uint32_t base = uint32_t(vs.size());
        const glm::vec3 albedo = scene.materials[mesh.material].albedo;
        for (size_t i = 0; i < mesh.positions.size(); ++i) vs.push_back({mesh.positions[i], mesh.normals[i], albedo});
        for (uint32_t idx : mesh.indices) is.push_back(base + idx);
    }
    r->vao_ = makeVertexArray(vertices, indices, r->vertices_, r->indices_);
    r->indexCount_ = int(indices.size());
    r->transparentIndexCount_ = int(transparentIndices.size());
    r->transparentOpacity_ = std::clamp(transparency.opacity, 0.0f, 1.0f);
    if (r->transparentIndexCount_ > 0) {
        r->transparentVao_ = makeVertexArray(transparentVertices, transparentIndices, r->transparentVertices_, r->transparentIndices_);
        r->transparentFlag_ = gl::compileProgram(kShader_gbuffer_vert, kShader_transparent_flag_frag, "transparent_flag", error);
        if (!r->transparentFlag_) return nullptr;
        r->transparentShade_ = gl::compileProgram(kShader_gbuffer_vert, kShader_transparent_forward_frag, "transparent_forward", error);
        if (!r->transparentShade_) return nullptr;
    }
    r->frameInfo_ = createBuffer(kInfoWords * 4);
    for (InfoCopy& c : r->infoCopies_) c.buffer = createBuffer(kInfoWords * 4, true);
    r->listCapacity_ = size_t(std::max(config.initialListPairs, 1u)) * 4;
    r->lists_ = createBuffer(r->listCapacity_);
    r->primaryMinDistance_ = kPrimaryMinDistanceFraction * scene.bounds.diagonal();
    r->vplMinDistance_ = kVplMinDistanceFraction * scene.bounds.diagonal();
    r->sceneBox_ = createBuffer(6 * sizeof(uint32_t));
    r->setLights({});
    return r;
}

ClusteredDeferredRenderer::~ClusteredDeferredRenderer() {
    for (InfoCopy& c : infoCopies_)
        if (c.fence) glDeleteSync(c.fence);
}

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
    gNormal_ = makeTexture(config_.compactGBuffer ? GL_RGB10_A2 : config_.halfGBuffer ? GL_RGBA16F : GL_RGBA32F, width, height);
    gAlbedo_ = makeTexture(config_.compactGBuffer ? GL_RGBA8 : config_.halfGBuffer ? GL_RGBA16F : GL_RGBA32F, width, height);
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
    // 32-px tiles, 54x that in 5D with 3x3 cells a face; the page table (config.pageTable) then keeps
    // the compaction's input to the pages in use.
    if (denseCapacity_ < size_t(clusters) * 4 || !clusterIds_) {
        ensure(clusterBits_, denseCapacity_, size_t(clusters) * 4);
        const size_t cap = denseCapacity_;
        clusterIds_ = createBuffer(cap);
        activeIndex_ = createBuffer(cap);
        clusterZ_ = createBuffer(cap * 2);
        normalBits_ = createBuffer(cap);
        std::vector<uint32_t> ids(cap / 4);
        std::iota(ids.begin(), ids.end(), 0u);
        glNamedBufferSubData(clusterIds_.handle(), 0, GLsizeiptr(cap), ids.data());
    }
    // The compaction's output must hold every cluster (gpu_primitives' contract); what follows it only
    // ever holds active clusters, of which there are no more than samples (plus transparent fragments).
    if (activeIdsCapacity_ < size_t(clusters) * 4 || !active_) ensure(active_, activeIdsCapacity_, size_t(clusters) * 4);
    // Transparent layers add clusters without bound per pixel: then only the grid bounds them.
    const uint32_t maxActive = transparentIndexCount_ > 0 ? clusters : std::min<uint32_t>(clusters, uint32_t(g.width) * uint32_t(g.height));
    if (activeCapacity_ < size_t(maxActive) * 4 || !counts_) {
        ensure(counts_, activeCapacity_, size_t(maxActive) * 4);
        boundsBuf_ = createBuffer(activeCapacity_ / 4 * sizeof(GpuBox));
        cones_ = createBuffer(activeCapacity_ / 4 * sizeof(glm::vec4));
        offsets_ = createBuffer(activeCapacity_);
    }
    const uint32_t pageClusters = std::max(config_.pageClusters, 1u);
    const uint32_t pages = divUp(clusters, pageClusters);
    if (config_.pageTable && (pageCapacity_ < size_t(pages) * 4 || !pageFlags_)) {
        ensure(pageFlags_, pageCapacity_, size_t(pages) * 4);
        pageIds_ = createBuffer(pageCapacity_);
        activePages_ = createBuffer(pageCapacity_);
        pageCounts_ = createBuffer(pageCapacity_);
        pageOffsets_ = createBuffer(pageCapacity_);
        std::vector<uint32_t> ids(pageCapacity_ / 4);
        std::iota(ids.begin(), ids.end(), 0u);
        glNamedBufferSubData(pageIds_.handle(), 0, GLsizeiptr(pageCapacity_), ids.data());
    }

    // Keys: §5.1's bits (and tiled mode's depth range) per sample.
    timer_.begin("Keys");
    const uint32_t zero = 0, zInit[2] = {0x7f7fffffu, 0u};
    glClearNamedBufferSubData(clusterBits_.handle(), GL_R32UI, 0, GLsizeiptr(clusters) * 4, GL_RED_INTEGER, GL_UNSIGNED_INT, &zero);
    if (g.tiled)
        glClearNamedBufferSubData(clusterZ_.handle(), GL_RG32UI, 0, GLsizeiptr(clusters) * 8, GL_RG_INTEGER, GL_UNSIGNED_INT, zInit);
    if (g.normalCells > 1)
        glClearNamedBufferSubData(normalBits_.handle(), GL_R32UI, 0, GLsizeiptr(clusters) * 4, GL_RED_INTEGER, GL_UNSIGNED_INT, &zero);
    if (config_.pageTable)
        glClearNamedBufferSubData(pageFlags_.handle(), GL_R32UI, 0, GLsizeiptr(pages) * 4, GL_RED_INTEGER, GL_UNSIGNED_INT, &zero);
    const GLuint k = keys_.handle();
    glUseProgram(k);
    glBindTextureUnit(0, gPosition_.handle());
    glBindTextureUnit(1, gNormal_.handle());
    bindSsbo(0, clusterBits_);
    bindSsbo(1, clusterZ_);
    bindSsbo(2, pixelClusters_);
    bindSsbo(3, config_.pageTable ? pageFlags_ : clusterZ_);
    bindSsbo(4, normalBits_);
    setKeyUniforms(keys_);
    glUniform1i(glGetUniformLocation(k, "uPageTable"), config_.pageTable ? 1 : 0);
    setNormalDecode(k);
    glUniform1ui(glGetUniformLocation(k, "uPageClusters"), pageClusters);
    glDispatchCompute(divUp(uint32_t(g.width), 8), divUp(uint32_t(g.height), 8), 1);
    glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);
    flagTransparent();

    // Compact: the ids of the clusters whose word is non-zero, in increasing order; the count stays on
    // the GPU, where the dispatch kernel turns it into the indirect sizes of Bounds and Assign.
    timer_.begin("Compact");
    glBindBuffer(GL_DISPATCH_INDIRECT_BUFFER, frameInfo_.handle());
    if (config_.pageTable) {
        // Paper IV's page table: compact the flagged pages (pages, not clusters, long), then each
        // flagged page counts its active clusters, a scan over pages places them, and each page writes
        // its clusters in order: the same increasing ids as the dense compaction.
        prims_->compact(pageIds_, activePages_, pages, &pageFlags_, frameInfo_, kInfoActivePages * 4);
        glUseProgram(pageArgs_.handle());
        bindSsbo(0, frameInfo_);
        set1u(pageArgs_, "uPages", pages);
        glDispatchCompute(1, 1, 1);
        glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT | GL_COMMAND_BARRIER_BIT);
        glClearNamedBufferSubData(pageCounts_.handle(), GL_R32UI, 0, GLsizeiptr(pages) * 4, GL_RED_INTEGER, GL_UNSIGNED_INT, &zero);
        const GLuint pe = pageExpand_.handle();
        glUseProgram(pe);
        bindSsbo(0, frameInfo_);
        bindSsbo(1, clusterBits_);
        bindSsbo(2, activePages_);
        bindSsbo(3, pageCounts_);  // per active page: its active-cluster count
        bindSsbo(4, active_);
        bindSsbo(5, pageOffsets_);
        set1u(pageExpand_, "uPageClusters", pageClusters);
        set1u(pageExpand_, "uClusters", clusters);
        set1i(pageExpand_, "uWrite", 0);
        glDispatchComputeIndirect(GLintptr(kInfoPageArgs * 4));
        glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);
        // The scan runs over every page (counts past the active pages are the cleared zeros).
        prims_->exclusiveScan(pageCounts_, pageOffsets_, pages);
        glUseProgram(pe);
        bindSsbo(0, frameInfo_);
        bindSsbo(1, clusterBits_);
        bindSsbo(2, activePages_);
        bindSsbo(3, pageCounts_);
        bindSsbo(4, active_);
        bindSsbo(5, pageOffsets_);
        set1i(pageExpand_, "uWrite", 1);
        glDispatchComputeIndirect(GLintptr(kInfoPageArgs * 4));
        glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);
    } else {
        prims_->compact(clusterIds_, active_, clusters, &clusterBits_, frameInfo_, kInfoActive * 4);
    }
    glUseProgram(dispatchArgs_.handle());
    bindSsbo(0, frameInfo_);
    // With the page table the active count is the total of the page scan.
    bindSsbo(1, config_.pageTable ? pageCounts_ : frameInfo_);
    bindSsbo(2, config_.pageTable ? pageOffsets_ : frameInfo_);
    set1u(dispatchArgs_, "uPages", config_.pageTable ? pages : 0u);
    set1i(dispatchArgs_, "uGroupTraversal", config_.groupTraversal ? 1 : 0);
    glDispatchCompute(1, 1, 1);
    glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT | GL_COMMAND_BARRIER_BIT);
    stats_.clusters = clusters;

    timer_.begin("Bounds");
    const GLuint bo = bounds_.handle();
    glUseProgram(bo);
    bindSsbo(0, clusterBits_);
    bindSsbo(1, clusterZ_);
    bindSsbo(2, active_);
    bindSsbo(3, activeIndex_);
    bindSsbo(4, boundsBuf_);
    bindSsbo(5, frameInfo_);
    bindSsbo(6, normalBits_);
    bindSsbo(7, cones_);
    glUniform2i(glGetUniformLocation(bo, "uSize"), g.width, g.height);
    glUniform1i(glGetUniformLocation(bo, "uTilePx"), g.tilePx);
    glUniform3i(glGetUniformLocation(bo, "uGrid"), g.tilesX, g.tilesY, g.slices);
    glUniform1i(glGetUniformLocation(bo, "uNormalCells"), g.normalCells);
    glUniform1i(glGetUniformLocation(bo, "uNormalGrid"), g.normalGrid);
    glUniform1f(glGetUniformLocation(bo, "uNear"), g.nearMeters);
    glUniform1f(glGetUniformLocation(bo, "uLogSliceRatio"), g.logSliceRatio);
    glUniform2f(glGetUniformLocation(bo, "uTanHalf"), g.tanHalfX, g.tanHalfY);
    glUniform1i(glGetUniformLocation(bo, "uTiled"), g.tiled ? 1 : 0);
    glDispatchComputeIndirect(GLintptr(kInfoBoundsArgs * 4));
    glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);
    if (g.normalCells > 1) coneSupport();

    // Assign: count, scan, fill. The scan covers the CPU-known bound on active clusters; the counts past
    // the active ones are cleared so they scan to the total.
    timer_.begin("AssignCount");
    glClearNamedBufferSubData(counts_.handle(), GL_R32UI, 0, GLsizeiptr(maxActive) * 4, GL_RED_INTEGER, GL_UNSIGNED_INT, &zero);
    setAssignUniforms(false);
    dispatchAssign();
    prims_->exclusiveScan(counts_, offsets_, maxActive);
    glUseProgram(dispatchTotal_.handle());
    bindSsbo(0, frameInfo_);
    bindSsbo(1, counts_);
    bindSsbo(2, offsets_);
    set1u(dispatchTotal_, "uScanCount", maxActive);
    glDispatchCompute(1, 1, 1);
    glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);

    timer_.begin("AssignFill");
    setAssignUniforms(true);
    if (!localIndex_.empty()) dispatchAssign();
    stats_.listCapacity = listCapacity_ / 4;
}

void ClusteredDeferredRenderer::coneSupport() {
    // Every sample's (and transparent fragment's) extent along its cluster's cone axis.
    const glm::mat4 viewFromWorld = lastParams_.camera.viewFromWorld();
    const GLuint cs = coneSupport_.handle();
    glUseProgram(cs);
    glBindTextureUnit(0, gPosition_.handle());
    bindSsbo(0, pixelClusters_);
    bindSsbo(1, activeIndex_);
    bindSsbo(2, cones_);
    bindSsbo(3, boundsBuf_);
    glUniform2i(glGetUniformLocation(cs, "uSize"), width_, height_);
    glUniformMatrix4fv(glGetUniformLocation(cs, "uViewFromWorld"), 1, GL_FALSE, glm::value_ptr(viewFromWorld));
    glDispatchCompute(divUp(uint32_t(width_), 8), divUp(uint32_t(height_), 8), 1);
    glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);
    if (transparentIndexCount_ > 0) {
        set1i(transparentFlag_, "uSupport", 1);
        bindSsbo(5, activeIndex_);
        bindSsbo(6, cones_);
        bindSsbo(7, boundsBuf_);
        flagTransparent();
        set1i(transparentFlag_, "uSupport", 0);
    }
}

void ClusteredDeferredRenderer::setKeyUniforms(const gl::Program& program) {
    const GpuClusterGrid& g = grid_;
    const GLuint k = program.handle();
    glProgramUniform2i(k, glGetUniformLocation(k, "uSize"), g.width, g.height);
    glProgramUniform1i(k, glGetUniformLocation(k, "uTilePx"), g.tilePx);
    glProgramUniform3i(k, glGetUniformLocation(k, "uGrid"), g.tilesX, g.tilesY, g.slices);
    glProgramUniform1f(k, glGetUniformLocation(k, "uNear"), g.nearMeters);
    glProgramUniform1f(k, glGetUniformLocation(k, "uInvLogSliceRatio"), 1.0f / g.logSliceRatio);
    glProgramUniform1i(k, glGetUniformLocation(k, "uTiled"), g.tiled ? 1 : 0);
    glProgramUniform1i(k, glGetUniformLocation(k, "uNormalGrid"), g.normalGrid);
    const glm::mat3 viewRotation(lastParams_.camera.viewFromWorld());
    glProgramUniformMatrix3fv(k, glGetUniformLocation(k, "uViewRotation"), 1, GL_FALSE, glm::value_ptr(viewRotation));
}

void ClusteredDeferredRenderer::setAssignUniforms(bool fill) {
    const uint32_t n = uint32_t(localIndex_.size());
    const GLuint a = assign_.handle();
    glUseProgram(a);
    bindSsbo(0, boundsBuf_);
    bindSsbo(1, nodes_);
    bindSsbo(2, sortedSpheres_);
    bindSsbo(3, mortonValues_);
    bindSsbo(4, localIndexBuffer_);
    bindSsbo(5, counts_);
    bindSsbo(6, offsets_);
    bindSsbo(7, lists_);
    bindSsbo(8, frameInfo_);
    bindSsbo(9, cones_);
    glUniform1ui(glGetUniformLocation(a, "uLightCount"), n);
    glUniform1i(glGetUniformLocation(a, "uLevels"), int(levelCount_.size()));
    if (!levelCount_.empty()) {
        glUniform1uiv(glGetUniformLocation(a, "uLevelOffset"), GLsizei(levelOffset_.size()), levelOffset_.data());
        glUniform1uiv(glGetUniformLocation(a, "uLevelCount"), GLsizei(levelCount_.size()), levelCount_.data());
    }
    glUniform1ui(glGetUniformLocation(a, "uListCapacity"), uint32_t(std::min<size_t>(listCapacity_ / 4, 0xffffffffu)));
    glUniform1i(glGetUniformLocation(a, "uCones"), grid_.normalCells > 1 ? 1 : 0);
    glUniform1i(glGetUniformLocation(a, "uFill"), fill ? 1 : 0);
}

void ClusteredDeferredRenderer::dispatchAssign() {
    // Group layout: one workgroup per cluster, folded into y past GL's guaranteed 65535 per dimension
    // (cluster_dispatch.comp computes the split); thread layout: 64 clusters a workgroup.
    glBindBuffer(GL_DISPATCH_INDIRECT_BUFFER, frameInfo_.handle());
    glDispatchComputeIndirect(GLintptr(kInfoAssignArgs * 4));
    glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);
}

void ClusteredDeferredRenderer::growLists(uint64_t pairs) {
    if (pairs > 0xffffffffull) log::error("light assignment: {} light-cluster pairs overflow the 32-bit list offsets", pairs);
    if (pairs * 4 > listCapacity_) ensure(lists_, listCapacity_, size_t(pairs) * 4);
}

void ClusteredDeferredRenderer::absorbFinishedFrames() {
    for (InfoCopy& c : infoCopies_) {
        if (!c.fence) continue;
        const GLenum state = glClientWaitSync(c.fence, 0, 0);
        if (state != GL_ALREADY_SIGNALED && state != GL_CONDITION_SATISFIED) continue;
        glDeleteSync(c.fence);
        c.fence = nullptr;
        uint32_t info[kInfoWords];
        glGetNamedBufferSubData(c.buffer.handle(), 0, sizeof(info), info);
        knownNeedPairs_ = std::max<uint64_t>(knownNeedPairs_, info[kInfoPairs]);
    }
    growLists(knownNeedPairs_);
    knownNeedPairs_ = 0;
}

void ClusteredDeferredRenderer::settle() {
    if (settled_) return;
    settled_ = true;
    if (lastMode_ == GpuShadingMode::Brute) return;
    uint32_t info[kInfoWords];
    glMemoryBarrier(GL_ALL_BARRIER_BITS);
    glGetNamedBufferSubData(frameInfo_.handle(), 0, sizeof(info), info);
    stats_.activeClusters = info[kInfoActive];
    stats_.pairs = info[kInfoPairs];
    stats_.listOverflow = stats_.listOverflow || info[kInfoOverflow] != 0;
    stats_.traversalTests = uint64_t(info[kInfoTestsLow]) | (uint64_t(info[kInfoTestsHigh]) << 32);
    // The lists of this frame are still to be read: the next frame grows the buffer.
    knownNeedPairs_ = std::max<uint64_t>(knownNeedPairs_, stats_.pairs);
    if (info[kInfoOverflow] != 0 && config_.rerenderOnOverflow && !rerendering_) {
        const GpuClusterStats first = stats_;
        rerendering_ = true;
        render(lastParams_, lastMode_, width_, height_);
        settle();
        rerendering_ = false;
        stats_.listOverflow = true;
        stats_.overflowRerenders = first.overflowRerenders + 1;
    }
}

// The G-buffer normal as stored (gbuffer.frag's uNormalEncode) back to [-1, 1]: n = stored * x + y.
void ClusteredDeferredRenderer::setNormalDecode(GLuint program) const {
    glProgramUniform2f(program, glGetUniformLocation(program, "uNormalDecode"), config_.compactGBuffer ? 2.0f : 1.0f,
                       config_.compactGBuffer ? -1.0f : 0.0f);
}

void ClusteredDeferredRenderer::shade(const GpuFrameParams& params, bool counting) {
    const GLuint s = shade_.handle();
    glUseProgram(s);
    glBindTextureUnit(0, gPosition_.handle());
    glBindTextureUnit(1, gNormal_.handle());
    glBindTextureUnit(2, gAlbedo_.handle());
    glBindImageTexture(0, output_.handle(), 0, GL_FALSE, 0, GL_WRITE_ONLY, GL_RGBA32F);
    setNormalDecode(s);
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

void ClusteredDeferredRenderer::flagTransparent() {
    if (transparentIndexCount_ == 0) return;
    // Depth test against the opaque depth, no writes: hidden transparent fragments flag nothing.
    glBindFramebuffer(GL_FRAMEBUFFER, fbo_.handle());
    glViewport(0, 0, width_, height_);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDepthMask(GL_FALSE);
    glColorMask(GL_FALSE, GL_FALSE, GL_FALSE, GL_FALSE);
    const GLuint f = transparentFlag_.handle();
    glUseProgram(f);
    setKeyUniforms(transparentFlag_);
    const Camera& cam = lastParams_.camera;
    const glm::mat4 viewFromWorld = cam.viewFromWorld();
    const glm::mat4 clipFromWorld = cam.clipFromView(float(width_) / float(height_)) * viewFromWorld;
    glUniformMatrix4fv(glGetUniformLocation(f, "uClipFromWorld"), 1, GL_FALSE, glm::value_ptr(clipFromWorld));
    glUniformMatrix4fv(glGetUniformLocation(f, "uViewFromWorld"), 1, GL_FALSE, glm::value_ptr(viewFromWorld));
    glUniform3fv(glGetUniformLocation(f, "uCameraPosition"), 1, glm::value_ptr(cam.position));
    glUniform1i(glGetUniformLocation(f, "uPageTable"), config_.pageTable ? 1 : 0);
    glUniform1ui(glGetUniformLocation(f, "uPageClusters"), std::max(config_.pageClusters, 1u));
    bindSsbo(0, clusterBits_);
    bindSsbo(1, clusterZ_);
    bindSsbo(3, config_.pageTable ? pageFlags_ : clusterZ_);
    bindSsbo(4, normalBits_);
    glBindVertexArray(transparentVao_.handle());
    glDrawElements(GL_TRIANGLES, transparentIndexCount_, GL_UNSIGNED_INT, nullptr);
    glBindVertexArray(0);
    glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
    glDepthMask(GL_TRUE);
    glDisable(GL_DEPTH_TEST);
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);
}

void ClusteredDeferredRenderer::shadeTransparent(const GpuFrameParams& params, const glm::mat4& clipFromWorld) {
    glMemoryBarrier(GL_FRAMEBUFFER_BARRIER_BIT | GL_SHADER_IMAGE_ACCESS_BARRIER_BIT);
    glBindFramebuffer(GL_FRAMEBUFFER, forwardFbo_.handle());
    glViewport(0, 0, width_, height_);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDepthMask(GL_FALSE);
    glEnable(GL_BLEND);
    // "Over": colour by the layer's opacity, alpha as coverage (alpha + (1 - alpha) * below).
    glBlendFuncSeparate(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA, GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
    const GLuint f = transparentShade_.handle();
    glUseProgram(f);
    setKeyUniforms(transparentShade_);
    const bool brute = lastMode_ == GpuShadingMode::Brute;
    bindSsbo(0, lightBuffer_);
    bindSsbo(1, globalIndexBuffer_);
    bindSsbo(3, brute ? lightBuffer_ : activeIndex_);
    bindSsbo(4, brute ? lightBuffer_ : counts_);
    bindSsbo(5, brute ? lightBuffer_ : offsets_);
    bindSsbo(6, brute ? lightBuffer_ : lists_);
    glUniformMatrix4fv(glGetUniformLocation(f, "uClipFromWorld"), 1, GL_FALSE, glm::value_ptr(clipFromWorld));
    glUniformMatrix4fv(glGetUniformLocation(f, "uViewFromWorld"), 1, GL_FALSE, glm::value_ptr(params.camera.viewFromWorld()));
    glUniform3fv(glGetUniformLocation(f, "uCameraPosition"), 1, glm::value_ptr(params.camera.position));
    glUniform1i(glGetUniformLocation(f, "uBrute"), brute ? 1 : 0);
    glUniform1ui(glGetUniformLocation(f, "uLightCount"), uint32_t(lights_.size()));
    glUniform1ui(glGetUniformLocation(f, "uGlobalCount"), uint32_t(globalIndex_.size()));
    glUniform3fv(glGetUniformLocation(f, "uAmbient"), 1, glm::value_ptr(params.ambient));
    glUniform1f(glGetUniformLocation(f, "uOpacity"), transparentOpacity_);
    glBindVertexArray(transparentVao_.handle());
    glDrawElements(GL_TRIANGLES, transparentIndexCount_, GL_UNSIGNED_INT, nullptr);
    glBindVertexArray(0);
    glDisable(GL_BLEND);
    glDepthMask(GL_TRUE);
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
    // What finished frames needed sizes this frame's lists; nothing here waits for the GPU.
    absorbFinishedFrames();
    lastMode_ = mode;
    lastParams_ = params;
    settled_ = false;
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
    glBindVertexArray(vao_.handle());
    if (config_.depthPrepass && indexCount_ > 0) {
        const GLuint dp = depthPrepass_.handle();
        glUseProgram(dp);
        glUniformMatrix4fv(glGetUniformLocation(dp, "uClipFromWorld"), 1, GL_FALSE, glm::value_ptr(clipFromWorld));
        glColorMask(GL_FALSE, GL_FALSE, GL_FALSE, GL_FALSE);
        glDrawElements(GL_TRIANGLES, indexCount_, GL_UNSIGNED_INT, nullptr);
        glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
        glDepthFunc(GL_EQUAL);
        glDepthMask(GL_FALSE);
    }
    glUseProgram(gbuffer_.handle());
    const GLuint gp = gbuffer_.handle();
    glUniformMatrix4fv(glGetUniformLocation(gp, "uClipFromWorld"), 1, GL_FALSE, glm::value_ptr(clipFromWorld));
    glUniformMatrix4fv(glGetUniformLocation(gp, "uViewFromWorld"), 1, GL_FALSE, glm::value_ptr(viewFromWorld));
    glUniform3fv(glGetUniformLocation(gp, "uCameraPosition"), 1, glm::value_ptr(cam.position));
    glUniform2f(glGetUniformLocation(gp, "uNormalEncode"), config_.compactGBuffer ? 0.5f : 1.0f, config_.compactGBuffer ? 0.5f : 0.0f);
    if (indexCount_ > 0) glDrawElements(GL_TRIANGLES, indexCount_, GL_UNSIGNED_INT, nullptr);
    glBindVertexArray(0);
    glDepthMask(GL_TRUE);
    glDepthFunc(GL_LESS);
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
    if (transparentIndexCount_ > 0) {
        timer_.begin("Transparent");
        shadeTransparent(params, clipFromWorld);
    }
    timer_.end();
    timer_.endFrame();
    if (mode != GpuShadingMode::Brute) {
        // A fenced copy of the frame's figures for a later frame to read once the GPU has passed it.
        InfoCopy& c = infoCopies_[nextInfoCopy_];
        nextInfoCopy_ = (nextInfoCopy_ + 1) % int(std::size(infoCopies_));
        if (c.fence) glDeleteSync(c.fence);
        glCopyNamedBufferSubData(frameInfo_.handle(), c.buffer.handle(), 0, 0, kInfoWords * 4);
        c.fence = glFenceSync(GL_SYNC_GPU_COMMANDS_COMPLETE, 0);
        glFlush();
    }
}

const GpuClusterStats& ClusteredDeferredRenderer::stats() {
    settle();
    return stats_;
}

GpuLightingCounts ClusteredDeferredRenderer::countLighting() {
    GpuLightingCounts c;
    if (!fbo_) return c;
    settle();
    shade(lastParams_, true);
    const std::vector<uint32_t> v = readBuffer<uint32_t>(countBuffer_, countBufferBytes_ / 4);
    for (size_t i = 0; i + 2 < v.size(); i += 3) {
        c.samples += v[i];
        c.evaluated += v[i + 1];
        c.exact += v[i + 2];
    }
    return c;
}

GpuMemory ClusteredDeferredRenderer::memory() {
    settle();
    GpuMemory m;
    m.lightBytes = lightBufferBytes_ + sphereCapacity_ * 2 + sphereCapacity_ / 2 + (localIndex_.size() + globalIndex_.size()) * 4;
    m.bvhBytes = nodeCapacity_;
    // Dense: bits, ids, active index (4 B each), z range (8 B), compaction output; compact: box (32 B),
    // count, offset.
    m.clusterBytes = denseCapacity_ * 6 + activeIdsCapacity_ + activeCapacity_ * (8 + 4 + 1 + 1) + pageCapacity_ * 5;
    m.listBytes = listCapacity_;
    m.gbufferBytes = size_t(width_) * size_t(height_) * (16 + 16 + 16 + 16 + 4 + 4);
    m.primitivesTempBytes = prims_ ? prims_->allocatedBytes() : 0;
    return m;
}

std::vector<float> ClusteredDeferredRenderer::readImage() {
    settle();
    return readTexture(output_, width_, height_);
}
std::vector<float> ClusteredDeferredRenderer::readPositionDepth() {
    settle();
    return readTexture(gPosition_, width_, height_);
}
std::vector<float> ClusteredDeferredRenderer::readNormals() {
    settle();
    return readTexture(gNormal_, width_, height_);
}
std::vector<float> ClusteredDeferredRenderer::readAlbedo() {
    settle();
    return readTexture(gAlbedo_, width_, height_);
}
std::vector<uint32_t> ClusteredDeferredRenderer::readPixelClusters() {
    settle();
    return readBuffer<uint32_t>(pixelClusters_, size_t(width_) * size_t(height_));
}
std::vector<uint32_t> ClusteredDeferredRenderer::readActiveClusters() {
    settle();
    return readBuffer<uint32_t>(active_, stats_.activeClusters);
}
std::vector<GpuBox> ClusteredDeferredRenderer::readBounds() {
    settle();
    return readBuffer<GpuBox>(boundsBuf_, stats_.activeClusters);
}
std::vector<glm::vec4> ClusteredDeferredRenderer::readCones() {
    settle();
    return readBuffer<glm::vec4>(cones_, stats_.activeClusters);
}
std::vector<glm::vec4> ClusteredDeferredRenderer::readViewSpheres() {
    settle();
    return readBuffer<glm::vec4>(spheres_, localIndex_.size());
}

std::vector<std::vector<uint32_t>> ClusteredDeferredRenderer::readLists() {
    settle();
    const uint32_t m = stats_.activeClusters;
    const std::vector<uint32_t> counts = readBuffer<uint32_t>(counts_, m);
    const std::vector<uint32_t> offsets = readBuffer<uint32_t>(offsets_, m);
    // Lists a truncated frame (no rerender) clamped stop at the capacity.
    const std::vector<uint32_t> lists = readBuffer<uint32_t>(lists_, size_t(std::min<uint64_t>(stats_.pairs, listCapacity_ / 4)));
    std::vector<std::vector<uint32_t>> out(m);
    for (uint32_t i = 0; i < m; ++i)
        if (counts[i] > 0) out[i].assign(lists.begin() + offsets[i], lists.begin() + offsets[i] + counts[i]);
    return out;
}

}  // namespace lw::gl45
