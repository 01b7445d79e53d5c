#version 330
// First-person debugging view: flat colours with a fixed directional light.
flat in vec3 v_color;
flat in vec3 v_normal;
out vec4 out_color;

void main() {
    vec3 n = normalize(v_normal);
    vec3 light = normalize(vec3(0.45, -0.6, 0.65));
    float lambert = 0.5 + 0.35 * max(dot(n, light), 0.0) + 0.15 * max(dot(n, vec3(-0.6, 0.5, 0.3)), 0.0);
    out_color = vec4(v_color * lambert, 1.0);
}
