#version 330
// The eyeball: refracting cornea over the iris and pupil, limbal ring, wet
// sclera with veins, the key-light highlight, and the lids' shadow.
#include "common.glsl"
#include "lids.glsl"

uniform mat3 u_rot;          // eye-local -> head frame
uniform vec3 u_centre;       // eye centre (mm)
uniform int u_eye;           // index into the lid uniforms
uniform float u_pupil_r;     // pupil radius (mm)
uniform sampler2D u_iris;    // polar: x angle, y pupil margin (0) .. limbus (1)
uniform sampler2D u_sclera;  // polar around the axis: x angle, y from the limbus backwards

in vec3 v_local;
in vec3 v_world;
out vec4 f_color;

vec3 env(vec3 r) {           // soft studio environment seen in the wet surfaces
    float sky = smoothstep(-0.3, 0.8, r.y);
    vec3 c = mix(vec3(0.025, 0.02, 0.02), vec3(0.35, 0.37, 0.40), sky);
    float win = smoothstep(0.80, 0.93, dot(r, u_key_dir));            // window around the key
    return c + win * vec3(1.6, 1.55, 1.5);
}

vec4 polar(sampler2D tex, vec2 xy, float v) {
    // textures are pre-filtered for the sizes they are seen at: no mipmaps, so
    // no seam where the angle wraps
    return texture(tex, vec2(atan(xy.y, xy.x) / (2.0 * PI) + 0.5, v));
}

// distance along unit ray (o, dir) to where it enters the ball (c, r); -1: a miss
float enter(vec3 o, vec3 dir, vec3 c, float r) {
    vec3 oc = o - c;
    float b = dot(oc, dir);
    float disc = b * b - (dot(oc, oc) - r * r);
    return disc >= 0.0 ? -b - sqrt(disc) : -1.0;
}

void main() {
    vec3 V = normalize(u_cam - v_world);                 // toward the viewer
    mat3 inv = transpose(u_rot);
    vec3 Vl = inv * V;
    // the globe is the union of the scleral ball and the corneal ball (whose part
    // behind the limbus lies inside the sclera's): the view ray, from the proxy
    // point (outside both), meets the surface where it first enters either
    float ts = enter(v_local, -Vl, vec3(0.0), R_EYE);
    float tc = enter(v_local, -Vl, vec3(0.0, 0.0, Z_CORNEA), R_CORNEA);
    float t = min(ts < 0.0 ? 1e9 : ts, tc < 0.0 ? 1e9 : tc);
    if (t > 1e8) discard;                                // beside the globe
    vec3 p = v_local - t * Vl;
    vec3 world = u_centre + u_rot * p;
    vec3 Ls = normalize(inv * u_key_dir);

    // lid shadow / occlusion on the globe, from the margins at this point
    vec4 lid = u_lid[u_eye];
    vec3 d = world - u_centre;
    vec2 m = lid_margins(d.x * lid.z, lid);
    float phi = lid_phi(d);
    float s = d.x * lid.z;
    float uc = s > 0.0 ? s / W_LAT : s / W_MED;
    float shade = mix(0.38, 1.0, smoothstep(0.0, 11.0, m.x - phi))
                * mix(0.7, 1.0, smoothstep(0.0, 5.0, phi - m.y))
                * mix(1.0, 0.45, smoothstep(0.45, 1.0, abs(uc)));

    float rs = length(p.xy);
    float limbus_w = fwidth(rs) + 0.18;
    float on_cornea = p.z > Z_LIMBUS - 0.8 ? smoothstep(R_LIMBUS + 0.05, R_LIMBUS - limbus_w, rs) : 0.0;
    if (p.z < Z_LIMBUS - 0.8) on_cornea = 0.0;

    // --- sclera
    vec3 Ns = normalize(p);
    float vsc = clamp((0.877 - Ns.z) * 1.14, 0.0, 1.0);              // limbus (0) .. 90 deg back (1)
    vec4 vein = polar(u_sclera, p.xy, vsc);
    vec3 sclera = vec3(0.74, 0.70, 0.66);
    sclera = mix(sclera, vec3(0.80, 0.60, 0.55), 0.35 * smoothstep(0.2, 0.9, vsc));  // pinker off-axis
    sclera = mix(sclera, vein.rgb, vein.a * 0.55);
    float nearlimb = smoothstep(R_LIMBUS + 1.2, R_LIMBUS, rs) * step(0.0, p.z);
    sclera *= 1.0 - 0.28 * nearlimb;                                 // limbal ring, outside
    sclera = mix(sclera, vec3(0.55, 0.58, 0.62), 0.35 * nearlimb);
    float caruncle = smoothstep(0.6, 0.95, -uc);                     // pink tissue, medial corner
    sclera = mix(sclera, vec3(0.75, 0.33, 0.30), 0.75 * caruncle);
    float diff = max((dot(Ns, Ls) + 0.4) / 1.4, 0.0);
    vec3 col_s = sclera * (0.42 + 0.62 * diff);

    vec3 Nw = u_rot * Ns;
    vec3 col = col_s;
    int id = 1;                                              // 0 pupil, 1 sclera, 2 iris

    if (on_cornea > 0.0) {
        vec3 Nc = normalize(p - vec3(0.0, 0.0, Z_CORNEA));
        vec3 rd = refract(-Vl, Nc, 1.0 / N_CORNEA);
        float t = (Z_IRIS - p.z) / min(rd.z, -1e-3);
        vec2 q = p.xy + t * rd.xy;
        float r = length(q);
        float px = fwidth(r) + 1e-4;
        float v = clamp((r - u_pupil_r) / (R_IRIS - u_pupil_r), 0.0, 1.0);  // radial deformation
        vec3 iris = from_srgb(polar(u_iris, q, v).rgb);
        // iris lit by the key through the cornea, its fibres slightly raised
        float il = 0.35 + 0.75 * clamp(0.35 + 0.65 * Ls.z, 0.0, 1.0);   // key through the cornea
        iris *= il;
        float limb = smoothstep(0.72, 1.0, r / R_IRIS);
        iris *= 1.0 - 0.62 * limb;                                   // limbal ring, inside
        float pupil = smoothstep(u_pupil_r + px, u_pupil_r - px, r);
        vec3 pcol = vec3(0.006, 0.005, 0.005);
        vec3 under = mix(iris, pcol, pupil);
        // beyond the iris edge the ray meets the sclera's inner side: limbal grey
        under = mix(under, vec3(0.16, 0.17, 0.19), smoothstep(R_IRIS, R_IRIS + 0.3, r));
        // cornea: Fresnel-weighted reflection of the room plus the key highlight
        vec3 Nwc = u_rot * Nc;
        vec3 R = reflect(-V, Nwc);
        float cosv = max(dot(Nwc, V), 0.0);
        float f1 = 1.0 - cosv, f2 = f1 * f1;
        float F = 0.025 + 0.975 * f2 * f2 * f1;
        vec3 cornea = under * (1.0 - F) + F * env(R);
        float hl = smoothstep(0.9965, 0.9993, dot(R, u_key_dir)) * 9.0
                 + smoothstep(0.990, 0.998, dot(R, u_fill_dir)) * 1.0;
        cornea += vec3(hl);
        col = mix(col_s, cornea, on_cornea);
        if (on_cornea > 0.5) id = pupil > 0.5 ? 0 : (r < R_IRIS ? 2 : 1);
    } else {
        // wet sclera: weak reflection
        vec3 R = reflect(-V, Nw);
        float cosv = max(dot(Nw, V), 0.0);
        float f1 = 1.0 - cosv, f2 = f1 * f1;
        float F = 0.02 + 0.5 * f2 * f2 * f1;
        col += F * env(R) * 0.6 + smoothstep(0.990, 0.998, dot(R, u_key_dir)) * 1.2;
    }
    col *= shade;
    // tear meniscus: a thin wet highlight along the lower lid margin
    float men = clamp(1.0 - abs(phi - m.y - 0.9) / 0.7, 0.0, 1.0) * step(0.02, lid.x);
    col += men * (1.0 - smoothstep(0.7, 1.0, abs(uc))) * vec3(0.10, 0.10, 0.11);
    if (u_ids == 1) {
        f_color = vec4(id == 0 ? vec3(0, 0, 1) : (id == 2 ? vec3(1, 0, 0) : vec3(0, 1, 0)), 1.0);
        return;
    }
    f_color = vec4(to_srgb(col), 1.0);
}
