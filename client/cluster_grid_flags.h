#pragma once
// The cluster grid's command-line flags (ClusterConfig, shared/cluster.h), one definition for the client
// and the harnesses that measure or sweep the grid (bench/clustering/grid_sweep.py passes these names).
#include <string>

#include <CLI/CLI.hpp>

#include "shared/cluster.h"

namespace lw {

inline void addClusterGridFlags(CLI::App& app, ClusterConfig& config) {
    app.add_option("--cluster-tiles", config.tilesY, "rows of screen tiles in the nearest cluster cascade")->check(CLI::Range(1, 4096))->capture_default_str();
    app.add_option("--cascades", config.cascadeCount, "cluster cascades after the near slab")
        ->check(CLI::Range(1, kMaxCascades - 1))
        ->capture_default_str();
    app.add_option("--cascade-weight", config.cascadeLogWeight, "cluster cascade c spans weight^c of cascade 0's log-depth range")
        ->check(CLI::Range(0.05f, 20.0f))
        ->capture_default_str();
    app.add_option("--near-slab", config.nearSlabFactor, "depths below the near plane x this form one slab of cascade-0 clusters")
        ->check(CLI::Range(1.0f, 1e4f))
        ->capture_default_str();
    app.add_option("--slice-depth", config.sliceDepthScale, "cluster slice depth over tile width (1: cube-shaped clusters)")
        ->check(CLI::Range(0.05f, 100.0f))
        ->capture_default_str();
}

}  // namespace lw
