#version 330
// The level's solids: hemisphere + key light, a grid on the top faces (contact shadows are
// multiplied in afterwards by shadow.glsl).
#if defined VERTEX_SHADER
uniform mat4 u_model;
uniform mat4 u_view_proj;
in vec3 in_position;
in vec3 in_normal;
in vec3 in_color;
in float in_top;
out vec3 v_world;
out vec3 v_normal;
out vec3 v_color;
out vec3 v_local;
out float v_top;
void main() {
    vec4 w = u_model * vec4(in_position, 1.0);
    v_world = w.xyz;
    v_normal = mat3(u_model) * in_normal;
    v_color = in_color;
    v_local = in_position;
    v_top = in_top;
    gl_Position = u_view_proj * w;
}
#elif defined FRAGMENT_SHADER
uniform vec3 u_eye;
uniform vec3 u_light_dir;      // unit, towards the light, display world
uniform float u_grid;          // grid spacing on the top faces, m
in vec3 v_world;
in vec3 v_normal;
in vec3 v_color;
in vec3 v_local;
in float v_top;
out vec4 f_color;

void main() {
    vec3 n = normalize(v_normal);
    vec3 base = v_color;
    if (v_top > 0.5) {
        vec2 g = v_local.xy / u_grid;
        vec2 dist = abs(fract(g - 0.5) - 0.5) / max(fwidth(g), vec2(1e-6));
        float line = 1.0 - min(min(dist.x, dist.y), 1.0);
        base = mix(base, base * 0.72, line * 0.7);
    }
    float diffuse = max(dot(n, u_light_dir), 0.0);
    float hemi = 0.5 + 0.5 * n.z;
    vec3 col = base * (0.30 + 0.25 * hemi + 0.65 * diffuse);
    vec3 v = normalize(u_eye - v_world);
    vec3 h = normalize(v + u_light_dir);
    float s2 = max(dot(n, h), 0.0);
    s2 *= s2; s2 *= s2; s2 *= s2; s2 *= s2; s2 *= s2;  // ^32 by squaring (cheaper than pow on llvmpipe)
    col += vec3(0.06) * s2;
    f_color = vec4(sqrt(max(col, vec3(0.0))), 1.0);  // gamma 2.0 (pow costs ~25 % of a frame on llvmpipe)
}
#endif
