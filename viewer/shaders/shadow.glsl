#version 330
// Contact shadows as deferred decals: one box per droplet (instanced) around the floor it can
// darken; each fragment rebuilds the level's surface point from the opaque pass's depth and
// multiplies the colour by the soft blob of that droplet, with the caustic the droplet focuses
// at its centre. Blending is 2x multiply (dst * 2 src), so factors up to 2 brighten.
#if defined VERTEX_SHADER
uniform mat4 u_view_proj;
in vec3 in_corner;      // unit box corner in [-1, 1]^3
in vec4 in_drop;        // droplet centre (display world) and radius, m
flat out vec4 v_drop;
void main() {
    // A truncated pyramid around the cone the shadow can reach: from 0.5 r above the centre
    // (half width 1.6 r) down to 2.5 r below it (half width 4.1 r), where the fade reaches 0.
    float r = in_drop.w;
    float u = in_corner.z * 0.5 + 0.5;                 // 0 at the bottom, 1 at the top
    float half_width = mix(4.1, 1.6, u) * r;
    vec3 p = in_drop.xyz + vec3(in_corner.xy * half_width, mix(-2.5, 0.5, u) * r);
    v_drop = in_drop;
    gl_Position = u_view_proj * vec4(p, 1.0);
}
#elif defined FRAGMENT_SHADER
uniform sampler2D u_depth;
uniform mat4 u_inv_view_proj;
uniform vec2 u_viewport;
flat in vec4 v_drop;
out vec4 f_color;
void main() {
    vec2 uv = gl_FragCoord.xy / u_viewport;
    float depth = texture(u_depth, uv).r;
    if (depth >= 1.0) discard;  // sky
    vec4 w = u_inv_view_proj * vec4(uv * 2.0 - 1.0, depth * 2.0 - 1.0, 1.0);
    vec3 p = w.xyz / w.w;
    vec3 d = v_drop.xyz - p;
    float r = v_drop.w;
    float along = d.z;                     // height of the droplet centre above this point
    float l2 = dot(d.xy, d.xy);
    float spread = r * (0.9 + 0.6 * max(along, 0.0) / r);
    if (along < -0.5 * r || along > 2.5 * r || l2 > 2.9 * spread * spread) discard;  // blob < 1 %
    float fade = clamp(1.0 - (along - r) / (1.5 * r), 0.0, 1.0);
    float occ = exp(-1.6 * l2 / (spread * spread)) * fade;
    float caustic = exp(-l2 / (0.12 * r * r)) * fade;
    float factor = (1.0 - 0.65 * occ) * (1.0 + 1.5 * caustic);   // on linear colour
    f_color = vec4(vec3(0.5 * sqrt(factor)), 1.0);     // the target is gamma (2.0) encoded
}
#endif
