#version 430
// GL-side reduction: per-face pixel counts of one view's scissor rectangle, added atomically into
// counts[id] (the ID already holds the view's base, see actor.vert). Used when the renderer is
// built with reduction="compute".
layout(local_size_x = 16, local_size_y = 16) in;
layout(r32ui, binding = 0) uniform readonly uimage2D ids;
layout(std430, binding = 1) buffer Counts { uint counts[]; };
uniform ivec4 rect;   // x, y, width, height in pixels

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (p.x >= rect.z || p.y >= rect.w) return;
    uint id = imageLoad(ids, rect.xy + p).r;
    if (id != 0u) atomicAdd(counts[id], 1u);
}
