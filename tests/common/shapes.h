// Generated test meshes: exact, small, and drawn in code so every test says
// what it runs on.
#pragma once

#include <cstdint>

#include "pare/core/mesh.h"

namespace pare::test {

// A UV sphere of radius r: `rings` latitude bands, `segments` longitudes. Closed, genus 0.
Mesh uv_sphere(int rings, int segments, float r = 1.0f);
// An icosphere: subdivided icosahedron projected on the sphere. Closed, genus 0.
Mesh icosphere(int subdivisions, float r = 1.0f);
// A torus with major radius R, minor radius r. Closed, genus 1 (Euler 0).
Mesh torus(int major_segments, int minor_segments, float R = 2.0f, float r = 0.5f);
// A flat n x n grid of quads split into triangles on z = 0, spanning [0,1]^2. One boundary loop.
Mesh grid(int n, float size = 1.0f);
// A grid with a square hole of `hole` cells in the middle (two boundary loops), spanning
// [0,1]^2; `hole` is clamped to 1..n-2 so at least one cell of border remains. Vertices
// inside the hole are not emitted (no unreferenced vertices).
Mesh grid_with_hole(int n, int hole);
// A closed cube made of n x n grids per face (sharp edges and corners), edge length
// `size`, centred on the origin; vertices along cube edges are shared (watertight).
Mesh cube(int n, float size = 1.0f);
// Adds deterministic noise of amplitude `amp` along each vertex' normal direction
// from the centroid (for spheres) using a seeded generator.
void jitter_radial(Mesh& m, float amp, std::uint32_t seed);

}  // namespace pare::test
