#version 330
// Actor triangles in world coordinates; in_id is the global face index + 1 (0 means "no face").
// The written ID is in_id plus the view's ID base, so one bincount over many views' pixels gives
// per-(view, face) counts.
// Depth ties: actor triangles are drawn with a polygon offset towards the eye (ACTOR_DEPTH_OFFSET,
// render/renderer.py), so an actor face wins a depth tie against a coplanar map face.
in vec3 in_pos;
in uint in_id;
uniform sampler2D views;   // per-view table, see map.geom
uniform int view;
flat out uint v_id;
#ifdef COLOR
in vec3 in_color;
in vec3 in_normal;
flat out vec3 v_color;
flat out vec3 v_normal;
#endif

void main() {
    mat4 mvp = mat4(texelFetch(views, ivec2(0, view), 0), texelFetch(views, ivec2(1, view), 0),
                    texelFetch(views, ivec2(2, view), 0), texelFetch(views, ivec2(3, view), 0));
    gl_Position = mvp * vec4(in_pos, 1.0);
    v_id = in_id + uint(texelFetch(views, ivec2(6, view), 0).x);
#ifdef COLOR
    v_color = in_color;
    v_normal = in_normal;
#endif
}
