#version 330
// Extrudes a height-map cell (i, j, h) into the solid box [i, i+1) g x [j, j+1) g x [0, h].
//
// cull == 0 (reference path): all six faces of every box.
// cull == 1 (planning path): emit nothing for a box that cannot change an actor pixel inside the
// scissor rectangle, and only the faces turned towards the eye. Both are exact:
//  - every corner outside one side of `rect` (a half-space test in homogeneous clip coordinates,
//    so it holds for the whole convex box, even across w = 0): no fragment inside the scissor;
//  - every corner farther than `max_w` (beyond the farthest actor corner, with a margin): the box
//    loses every depth test against an actor fragment;
//  - a face whose outward normal points away from the eye is hidden behind its own box. When the
//    eye is closer to the box than the near plane's reach (which could clip the faces turned
//    towards it) all six faces are drawn, as in the reference path.
layout(points) in;
layout(triangle_strip, max_vertices = 24) out;

in vec3 v_cell[];

// The drawn view's row of the per-view table (render/targets.py, _ViewTable), bound per draw:
// the clip-from-world matrix, the scissor rectangle in NDC (x0, y0, x1, y1), the eye position and
// max_w, the view's ID base (x) and the near plane's reach (y).
layout(std140) uniform View {
    mat4 mvp;
    vec4 rect;
    vec4 eye_w;
    vec4 extra;
};
uniform float grid;
uniform int cull;

flat out uint v_id;      // the view's ID base: the map is face 0 of its view
#ifdef COLOR
flat out vec3 v_color;
flat out vec3 v_normal;
uniform float max_height;
#endif

vec4 P[8];   // corner k: bit 0 -> x1, bit 1 -> y1, bit 2 -> top
uint id_base;

void quad(int a, int b, int c, int d, vec3 n) {
    // a, b, c, d counter-clockwise seen from outside
#ifdef COLOR
    float shade = 0.35 + 0.65 * clamp(v_cell[0].z / max_height, 0.0, 1.0);
    v_color = vec3(0.62, 0.6, 0.66) * shade;
    v_normal = n;
#endif
    v_id = id_base; gl_Position = P[a]; EmitVertex();
    v_id = id_base; gl_Position = P[b]; EmitVertex();
    v_id = id_base; gl_Position = P[d]; EmitVertex();
    v_id = id_base; gl_Position = P[c]; EmitVertex();
    EndPrimitive();
}

void main() {
    vec3 eye = eye_w.xyz;
    float max_w = eye_w.w;
    id_base = uint(extra.x);
    float near_reach = extra.y;
    float x0 = v_cell[0].x * grid, x1 = x0 + grid;
    float y0 = v_cell[0].y * grid, y1 = y0 + grid;
    float h = v_cell[0].z;
    for (int k = 0; k < 8; k++) {
        vec3 p = vec3((k & 1) != 0 ? x1 : x0, (k & 2) != 0 ? y1 : y0, (k & 4) != 0 ? h : 0.0);
        P[k] = mvp * vec4(p, 1.0);
    }
    bool all_faces = true;
    if (cull != 0) {
        bool left = true, right = true, below = true, above = true, far = true;
        for (int k = 0; k < 8; k++) {
            vec4 q = P[k];
            left = left && (q.x < rect.x * q.w);
            right = right && (q.x > rect.z * q.w);
            below = below && (q.y < rect.y * q.w);
            above = above && (q.y > rect.w * q.w);
            far = far && (q.w > max_w);
        }
        if (left || right || below || above || far) return;
        vec3 gap = max(max(vec3(x0, y0, 0.0) - eye, eye - vec3(x1, y1, h)), vec3(0.0));
        all_faces = length(gap) < near_reach;
    }
    if (all_faces || eye.z > h)   quad(4, 5, 7, 6, vec3(0.0, 0.0, 1.0));   // top
    if (all_faces || eye.z < 0.0) quad(0, 2, 3, 1, vec3(0.0, 0.0, -1.0));  // bottom
    if (all_faces || eye.x > x1)  quad(1, 3, 7, 5, vec3(1.0, 0.0, 0.0));   // +x
    if (all_faces || eye.x < x0)  quad(2, 0, 4, 6, vec3(-1.0, 0.0, 0.0));  // -x
    if (all_faces || eye.y > y1)  quad(3, 2, 6, 7, vec3(0.0, 1.0, 0.0));   // +y
    if (all_faces || eye.y < y0)  quad(0, 1, 5, 4, vec3(0.0, -1.0, 0.0));  // -y
}
