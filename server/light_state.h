#pragma once
// The one lighting solution all clients share (thesis §4.2: "a single indirect illumination
// solution is valid for all clients"): id -> light, with the version at which each field last
// changed. A client is described by the version it acknowledged alone, so serving it needs no
// per-client copy of the lights: the deltas it lacks are the fields newer than its version.
//
// Encoded updates are shared too: every client that acknowledged the same version and announced the
// same capabilities gets the very same bytes, so they are encoded once (encodedChangesSince) and the
// sessions only hold references. That is what keeps a client's cost near a socket and a few timers.
#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <vector>

#include "protocol/messages.h"
#include "shared/light.h"
#include "shared/scene.h"

namespace lw {

// How a client wants its updates, from its Hello.
struct UpdateEncoding {
    bool positionDelta = false;  // kCapabilityPositionDelta
    bool multipart = false;      // kCapabilityMultipart
    bool zstd = false;           // kCapabilityZstd
    bool fieldDeltas = false;    // kCapabilityFieldDeltas: the compact layout, with code changes
    bool operator==(const UpdateEncoding&) const = default;
};
UpdateEncoding encodingFor(uint32_t capabilities);

// One update as frames ready for the socket (several when it is split into LightUpdateParts).
struct EncodedUpdate {
    uint64_t baseVersion = 0;
    uint64_t version = 0;
    size_t deltaCount = 0;
    size_t bytes = 0;  // all frames together
    std::vector<std::shared_ptr<const std::vector<uint8_t>>> frames;
};

// The bounds light positions are quantised in: every light at every time, not only the geometry, since
// animated lights can leave the geometry's box (protocol/quantize.h clamps), plus a 1 % margin.
protocol::Bounds quantizationBoundsFor(const Scene& scene);

class LightState {
public:
    explicit LightState(protocol::QuantizationContext quantization) : quantization_(quantization) {}

    uint64_t version() const { return version_; }
    size_t size() const { return liveCount_; }

    // Makes `lights` the whole light set (ids need not be dense). Only differences that survive
    // quantisation count as changes, so sub-resolution wobble costs no bytes. Returns the number
    // of lights added, changed or removed; the version advances when that is non-zero.
    size_t replace(const std::vector<Light>& lights);

    // What brings a client that acknowledged `baseVersion` up to version(); 0 means it has nothing
    // and gets a snapshot. The update's version is version(). With `positionDelta`, a moved light
    // whose previous position the client holds gets FieldPositionDelta when that is shorter; with
    // `fieldDeltas` the update is in the compact layout and a changed direction, intensity or range
    // whose previous code the client holds goes as a code change when that is shorter.
    protocol::LightUpdate changesSince(uint64_t baseVersion, bool positionDelta = false, bool fieldDeltas = false) const;

    // changesSince, encoded as frames (split into parts when it exceeds one frame and the client
    // can take parts); cached until the version advances. Null when the update cannot be sent to
    // this client (larger than one frame and no multipart support).
    std::shared_ptr<const EncodedUpdate> encodedChangesSince(uint64_t baseVersion, UpdateEncoding encoding) const;

    // --- clients with a light budget (Hello.lightBudget) ---
    // The ids (sorted) of the `budget` lights that matter most now: primary lights first, then VPLs
    // by contribution, luminance(intensity) x range^2 (a VPL's flux is pi x intensity, and range^2
    // is the area it lights, by construction of the range; instant_radiosity.cpp). Cached per version.
    std::vector<uint32_t> mostImportant(size_t budget) const;
    // The update that takes a budget client from holding `held` at `baseVersion` to holding `wanted`
    // at version(): removals for held lights not wanted, full records for wanted lights not held,
    // changed fields for the rest.
    protocol::LightUpdate changesForSubset(uint64_t baseVersion, const std::vector<uint32_t>& held, const std::vector<uint32_t>& wanted,
                                           bool positionDelta, bool fieldDeltas = false) const;
    // Frames for an update (shared by both paths above).
    std::shared_ptr<const EncodedUpdate> encode(protocol::LightUpdate update, UpdateEncoding encoding) const;

    // Forgets removed lights that every client has already been told about.
    void pruneRemovedBefore(uint64_t oldestAckedVersion);

    const protocol::QuantizationContext& quantization() const { return quantization_; }
    // Bytes held by the shared solution (entries and caches), for /metrics.
    size_t memoryEstimateBytes() const;

private:
    static constexpr int kFieldCount = 6;  // type, position, direction, intensity, range, cone
    static constexpr uint64_t kNoVersion = UINT64_MAX;
    struct Entry {
        Light light;  // as the client will decode it (quantised)
        std::array<uint64_t, kFieldCount> fieldVersion{};
        uint64_t createdVersion = 0;
        uint64_t changedVersion = 0;
        // The position code before the last move and the version since which clients held it, so a
        // client one move behind gets the move as a short code delta (FieldPositionDelta).
        protocol::PositionCode positionCode;
        protocol::PositionCode previousPositionCode;
        uint64_t previousPositionVersion = kNoVersion;
        // The same for the fields a compact update sends as code changes (kCapabilityFieldDeltas).
        protocol::OctCode previousDirectionCode;
        uint32_t previousIntensityCode = 0;
        uint16_t previousRangeCode = 0;
        uint64_t previousDirectionVersion = kNoVersion;
        uint64_t previousIntensityVersion = kNoVersion;
        uint64_t previousRangeVersion = kNoVersion;
        bool removed = false;
        // The unquantised light last given to replace() and the replace() call that last saw it: an
        // unchanged light is recognised by comparing floats, without quantising it again.
        Light input;
        uint64_t seenInReplace = 0;
    };
    protocol::LightDelta deltaFor(uint32_t id, const Entry& e, uint64_t baseVersion, bool positionDelta, bool fieldDeltas) const;

    protocol::QuantizationContext quantization_;
    std::map<uint32_t, Entry> entries_;
    uint64_t version_ = 0;
    uint64_t replaceCount_ = 0;
    size_t liveCount_ = 0;

    struct CacheKey {
        uint64_t baseVersion;
        UpdateEncoding encoding;
        bool operator==(const CacheKey&) const = default;
    };
    mutable uint64_t cacheVersion_ = 0;
    mutable std::vector<std::pair<CacheKey, std::shared_ptr<const EncodedUpdate>>> cache_;
    mutable uint64_t rankingVersion_ = kNoVersion;
    mutable std::vector<uint32_t> ranking_;  // ids, most important first
};

}  // namespace lw
