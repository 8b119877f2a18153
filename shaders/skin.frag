#version 330
// Skin around the eyes, with the palpebral fissures cut out where the lids are
// open, the moist lid rim, lash lines and lashes.  Drawn twice:
// u_pass 0: opaque skin only (writes depth, so the eyes behind are culled early);
// u_pass 1: after the eyes, blends the anti-aliased fissure edge and lashes.
#include "common.glsl"
#include "lids.glsl"

uniform int u_pass;

in vec3 v_world;
in vec3 v_colour;
in float v_phi;
out vec4 f_color;

// a hash of an integer-valued n in [0, 1): integer mixing, no sin (cheap on software GL)
float hash(float n) {
    uint h = uint(int(n)) * 0x9E3779B1u;
    h ^= h >> 15u; h *= 0x85EBCA77u; h ^= h >> 13u;
    return float(h >> 8u) * (1.0 / 16777216.0);
}

void main() {
    int e = lid_eye(v_world);
    vec4 lid = u_lid[e];
    vec3 d = v_world - u_eye_centre[e];
    float s = d.x * lid.z;
    vec2 m = lid_margins(s, lid);
    float phi = v_phi;
    float inside = min(m.x - phi, phi - m.y);                 // deg; > 0 inside the opening
    float fw = max(fwidth(inside), 1e-4);                     // (before any discard)
    // early outs, each exactly what the full computation below would decide:
    // pass 0 keeps only covered skin (alpha 1), pass 1 only the opening (alpha < 1)
    if (u_pass == 0 ? inside > 0.0 : (inside <= 0.0 || u_ids == 1)) discard;
    if (u_ids == 1) {
        f_color = vec4(0.0, 0.0, 0.0, 1.0);
        return;
    }
    float cover = inside <= 0.0 ? 1.0 : 1.0 - clamp(inside / fw, 0.0, 1.0);
    bool upper = (m.x - phi) < (phi - m.y);
    float uu = s > 0.0 ? s / W_LAT : s / W_MED;

    // lashes: thin dark strands hanging over the opening just below the upper margin
    float open_deg = m.x - m.y;
    float strand = 0.0;
    float below = m.x - phi;                                   // deg below the upper margin
    // (a strand reaches at most 5.5 deg over the eye and 9 deg up the lid)
    if ((upper || open_deg <= 0.0) && below > -9.0 && below < 5.5) {
        // strands fan out and slant laterally; below > 0 hangs over the eye,
        // below < 0 lies on the lid skin above the margin (the lashes curl up)
        float bend = -below / 10.0;                                 // 0 at the root, 1 at ~10 deg
        float slant = 1.6 * bend * bend * (0.25 + uu) + 0.5 * bend * (hash(floor(s * 1.3)) - 0.5);
        float k = (s - slant) * 3.3;                                // tips lean laterally
        float id = floor(k);
        float f = fract(k) - 0.5 + 0.4 * (hash(id) - 0.5);
        float down = 2.0 + 3.5 * hash(id + 7.0);                  // deg over the eye
        float up = (3.5 + 6.5 * hash(id + 3.0)) * (0.6 + 0.5 * smoothstep(-0.6, 0.8, uu));
        float along = below > 0.0 ? 1.0 - below / down : 1.0 + below / up;
        float wid = 0.30 - 0.12 * clamp(1.0 - along, 0.0, 1.0);     // taper to the tips
        strand = smoothstep(wid, wid * 0.3, abs(f)) * sqrt(clamp(along, 0.0, 1.0));
        strand *= smoothstep(1.0, 0.6, abs(uu)) * (0.35 + 0.65 * smoothstep(-0.9, 0.7, uu));
    }
    float a = max(cover, 0.85 * strand * step(0.0, below));
    if (u_pass == 0 && a < 1.0) discard;
    if (u_pass == 1 && (a >= 1.0 || a <= 0.0)) discard;

    vec3 col = v_colour;
    // the margin: moist pink rim, then the dark lash line (upper lid strong, lower faint)
    float beyond = max(-inside, 0.0);                          // deg outside the opening
    float fis = smoothstep(1.0, 0.75, abs(uu));
    float rim = clamp(1.0 - beyond / 1.6, 0.0, 1.0) * fis * step(0.02, lid.x);
    col = mix(col, vec3(0.42, 0.17, 0.15), 0.6 * rim);
    // (measured from each margin, so a closed lid keeps its lash line along the seam)
    float above_up = phi - m.x, below_lo = m.y - phi;
    float lashline = above_up >= 0.0 ? clamp(1.0 - (above_up - 0.3) / 2.6, 0.0, 1.0)
                   : (below_lo >= 0.0 ? 0.3 * clamp(1.0 - (below_lo - 0.2) / 1.4, 0.0, 1.0) : 0.0);
    col = mix(col, vec3(0.02, 0.015, 0.015), 0.85 * lashline * fis);
    col = mix(col, vec3(0.015, 0.01, 0.01), below > 0.0 ? strand : 0.8 * strand);
    f_color = vec4(to_srgb(col), a);
}
