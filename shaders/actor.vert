#version 330
// Actor triangles in world coordinates; in_id is the global face index + 1 (0 means "no face").
// The written ID is in_id plus the view's ID base, so one bincount over many views' pixels gives
// per-(view, face) counts.
// Depth ties: actor triangles are drawn with a polygon offset towards the eye (ACTOR_DEPTH_OFFSET,
// render/renderer.py), so an actor face wins a depth tie against a coplanar map face.
in vec3 in_pos;
in uint in_id;
// The drawn view's row of the per-view table (see map.geom), bound per draw.
layout(std140) uniform View {
    mat4 mvp;      // clip from world
    vec4 rect;     // scissor rectangle in NDC
    vec4 eye_w;    // eye position, max_w
    vec4 extra;    // ID base, near plane's reach
};
flat out uint v_id;
#ifdef COLOR
in vec3 in_color;
in vec3 in_normal;
flat out vec3 v_color;
flat out vec3 v_normal;
#endif

void main() {
    gl_Position = mvp * vec4(in_pos, 1.0);
    v_id = in_id + uint(extra.x);
#ifdef COLOR
    v_color = in_color;
    v_normal = in_normal;
#endif
}
