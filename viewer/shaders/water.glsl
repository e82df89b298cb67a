#version 330
// Water: refraction of the opaque level behind (sampled from its texture along the refracted
// ray), Schlick Fresnel blend with a sky reflection, Blinn-Phong highlights of two lights.
#if defined VERTEX_SHADER
uniform mat4 u_model;
uniform mat4 u_view_proj;
in vec3 in_position;
in vec3 in_normal;
out vec3 v_world;
out vec3 v_normal;
void main() {
    vec4 w = u_model * vec4(in_position, 1.0);
    v_world = w.xyz;
    v_normal = mat3(u_model) * in_normal;
    gl_Position = u_view_proj * w;
}
#elif defined FRAGMENT_SHADER
uniform sampler2D u_scene;      // the opaque pass, gamma encoded
uniform mat4 u_view_proj;
uniform vec3 u_eye;
uniform vec3 u_light_dir;
uniform vec3 u_fill_dir;
uniform float u_thickness;      // how far behind the surface the refracted ray samples, m
uniform vec3 u_sky_low;
uniform vec3 u_sky_high;
in vec3 v_world;
in vec3 v_normal;
out vec4 f_color;

const float ETA = 1.0 / 1.333;  // air to water
const float F0 = 0.02;          // reflectance of water at normal incidence

void main() {
    vec3 n = normalize(v_normal);
    vec3 v = normalize(u_eye - v_world);
    if (dot(n, v) < 0.0) n = -n;
    float cos_v = clamp(dot(n, v), 0.0, 1.0);
    float fresnel = F0 + (1.0 - F0) * pow(1.0 - cos_v, 5.0);

    vec3 refr = refract(-v, n, ETA);
    vec4 clip = u_view_proj * vec4(v_world + refr * u_thickness, 1.0);
    vec2 uv = clamp(clip.xy / max(clip.w, 1e-6) * 0.5 + 0.5, vec2(0.001), vec2(0.999));
    vec3 behind = texture(u_scene, uv).rgb;
    behind *= behind;  // gamma 2.0 decode
    // Grazing rays travel further through the water: absorb a little more towards the rim.
    vec3 transmitted = behind * mix(vec3(0.62, 0.78, 0.88), vec3(0.90, 0.97, 1.0), cos_v) + vec3(0.010, 0.020, 0.030);

    vec3 r = reflect(-v, n);
    vec3 sky = mix(u_sky_low, u_sky_high, clamp(r.z * 0.5 + 0.5, 0.0, 1.0));
    vec3 col = mix(transmitted, sky, fresnel);

    vec3 h1 = normalize(v + u_light_dir);
    vec3 h2 = normalize(v + u_fill_dir);
    float spec = 2.5 * pow(max(dot(n, h1), 0.0), 240.0) + 0.20 * pow(max(dot(n, h1), 0.0), 30.0)
               + 0.8 * pow(max(dot(n, h2), 0.0), 120.0);
    col += vec3(spec);
    f_color = vec4(sqrt(max(col, vec3(0.0))), 1.0);
}
#endif
