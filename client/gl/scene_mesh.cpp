#include "client/gl/scene_mesh.h"

#include <cstdint>
#include <vector>

namespace lw::gl {
namespace {

struct Vertex {
    glm::vec3 position;
    glm::vec3 normal;
    glm::vec3 albedo;
};
static_assert(sizeof(Vertex) == 36, "tightly packed vertex layout the attribute pointers assume");

}  // namespace

SceneMesh SceneMesh::upload(const Scene& scene) {
    std::vector<Vertex> vertices;
    std::vector<uint32_t> indices;
    for (const auto& mesh : scene.meshes) {
        const uint32_t base = static_cast<uint32_t>(vertices.size());
        const glm::vec3 albedo = scene.materials[mesh.material].albedo;
        for (size_t i = 0; i < mesh.positions.size(); ++i) vertices.push_back({mesh.positions[i], mesh.normals[i], albedo});
        for (uint32_t idx : mesh.indices) indices.push_back(base + idx);
    }
    SceneMesh m;
    m.vao_ = VertexArray::create();
    m.vertices_ = Buffer::create();
    m.indices_ = Buffer::create();
    glBindVertexArray(m.vao_.handle());
    glBindBuffer(GL_ARRAY_BUFFER, m.vertices_.handle());
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(vertices.size() * sizeof(Vertex)), vertices.data(), GL_STATIC_DRAW);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, m.indices_.handle());
    glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(indices.size() * sizeof(uint32_t)), indices.data(), GL_STATIC_DRAW);
    for (GLuint a = 0; a < 3; ++a) {
        glEnableVertexAttribArray(a);
        glVertexAttribPointer(a, 3, GL_FLOAT, GL_FALSE, sizeof(Vertex), reinterpret_cast<const void*>(a * sizeof(glm::vec3)));
    }
    glBindVertexArray(0);
    m.indexCount_ = static_cast<GLsizei>(indices.size());
    m.bytes_ = vertices.size() * sizeof(Vertex) + indices.size() * sizeof(uint32_t);
    return m;
}

void SceneMesh::draw() const {
    glBindVertexArray(vao_.handle());
    glDrawElements(GL_TRIANGLES, indexCount_, GL_UNSIGNED_INT, nullptr);
    glBindVertexArray(0);
}

}  // namespace lw::gl
