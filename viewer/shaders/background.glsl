#version 330
// Full-screen triangle with a vertical sky gradient (no vertex buffer: gl_VertexID).
#if defined VERTEX_SHADER
out float v_height;
void main() {
    vec2 p = vec2((gl_VertexID == 1) ? 3.0 : -1.0, (gl_VertexID == 2) ? 3.0 : -1.0);
    v_height = p.y * 0.5 + 0.5;
    gl_Position = vec4(p, 1.0, 1.0);
}
#elif defined FRAGMENT_SHADER
in float v_height;
uniform vec3 u_bottom;
uniform vec3 u_top;
out vec4 f_color;
void main() {
    f_color = vec4(mix(u_bottom, u_top, clamp(v_height, 0.0, 1.0)), 1.0);
}
#endif
