// The float32-filtered BVH traversal of kernels/raycast_filtered.py: the body of its native
// functions filter_traverse (two slots) and filter_traverse_n (FILTER_SLOTS slots). It is not a
// translation unit of its own: raycast_filtered.py reads it at import and passes it, after two
// defines, to wp.func_native, which pastes it into the function
//
//   (bvh: uint64, rows32: vec4f array, org, e, rcp: vec3f, kb: float, cull: int,
//    maxd, m32, lim: float) -> (slots..., overflow, limit bits)
//
// The defines (undefined again at the end, as both variants share the generated source):
//   CK_FILTER_KA     float literal: FILTER_KAPPA (u32 + u64), the triangle's share of the bound
//   CK_FILTER_SLOTS  2: slots c0, c1 in registers, returns wp::vec4i; more: arrays cs, ls,
//                    returns wp::vec_t<CK_FILTER_SLOTS + 2, int>
//
// It runs over Warp's own BVH (wp.Bvh: nodes as two packed halves, leaves as ranges of
// primitive_indices; camkernels/raycast.py filter_enabled checks that layout and self-tests this
// traversal at its first use on a device): nearest child first, a stack of packed nodes, every
// box test Warp's intersect_ray_aabb on the float32 ray (org + t e, e a unit vector) with the
// limit maxd, and each leaf triangle tested in float32 against rows32 (X0 - centre, X1 - X0,
// X2 - X0, L1 norms in w).
// Moeller-Trumbore without the division: det = e1 . (e x e2), U = T . (e x e2), V = e . (T x e1),
// S = e2 . (T x e1) with T = org - (X0 - centre); each computed value is within FILTER_KAPPA u of
// the product of its factors' L1 norms of its exact value (ka: the triangle's share, kb: the
// ray's; the derivation at FILTER_KAPPA), so a triangle with U, V or det - U - V below minus its
// bound (signs taken from det) is a miss in exact arithmetic, and for the float64 watertight test
// too; with |det| above its bound, t = S / det lies in [t - et, t + et]. A possible hit within the
// limit takes a slot (or a slot whose hit starts beyond the limit); a certain one (inside by more
// than the bounds, strictly inside the clipped span by the margin m32) lowers the limit to its
// t + et + m32. Overflow: more possible hits than slots, or a stack deeper than 32.

    static_assert(sizeof(wp::BVHPackedNodeHalf) == 16, "a node half: three floats and one packed int");
    const wp::BVH b = wp::bvh_get(bvh);
    const float inf = INFINITY;
    const float ka = CK_FILTER_KA;
    const float sq3 = 1.7320509f;
    const float tiny = 1.0e-37f;
    uint64_t stack[32];
    int sp = 0;
    int over = 0;
#if CK_FILTER_SLOTS == 2
    int c0 = -1, c1 = -1;
    float l0 = 0.0f, l1 = 0.0f;
#else
    int cs[CK_FILTER_SLOTS];
    float ls[CK_FILTER_SLOTS];
    for (int k = 0; k < CK_FILTER_SLOTS; ++k) {
        cs[k] = -1;
        ls[k] = 0.0f;
    }
#endif
    const float* rw = reinterpret_cast<const float*>(rows32.data);
    auto half = [&](const wp::BVHPackedNodeHalf* nodes, int k, float& x, float& y, float& z, unsigned int& w) {
#if defined(__CUDA_ARCH__)
        const float4 f = __ldg(reinterpret_cast<const float4*>(nodes) + k);
        x = f.x; y = f.y; z = f.z; w = __float_as_uint(f.w);
#else
        const wp::BVHPackedNodeHalf n = nodes[k];
        x = n.x; y = n.y; z = n.z; w = n.i | (n.b << 31);
#endif
    };
    auto row = [&](int k, float& x, float& y, float& z, float& w) {
#if defined(__CUDA_ARCH__)
        const float4 f = __ldg(reinterpret_cast<const float4*>(rw) + k);
        x = f.x; y = f.y; z = f.z; w = f.w;
#else
        x = rw[4 * k]; y = rw[4 * k + 1]; z = rw[4 * k + 2]; w = rw[4 * k + 3];
#endif
    };
    // a node: (leaf flag << 62) | (upper half's link << 31) | lower half's link
    auto pack = [](unsigned int lw, unsigned int uw) -> uint64_t {
        return ((uint64_t)(lw >> 31) << 62) | ((uint64_t)(uw & 0x7fffffffu) << 31) | (uint64_t)(lw & 0x7fffffffu);
    };
    float lx, ly, lz, ux, uy, uz;
    unsigned int lw, uw;
    const int root = *b.root;
    half(b.node_lowers, root, lx, ly, lz, lw);
    half(b.node_uppers, root, ux, uy, uz, uw);
    uint64_t node = pack(lw, uw);
    // "while-while" (Aila and Laine 2009): internal nodes until a leaf, then the leaf, so a warp's
    // rays step through nodes together and then test their leaves together (chosen by
    // measurement, bench/RESULTS.md)
    for (;;) {
        while ((node >> 62) == 0) {
            // an internal node: its children's boxes tested, the nearer one next, the other
            // pushed (the traversal ends at "done" when nothing is left)
            const int first = (int)(node & 0x7fffffffu);
            const int second = (int)((node >> 31) & 0x7fffffffu);
            float a0x, a0y, a0z, b0x, b0y, b0z, a1x, a1y, a1z, b1x, b1y, b1z;
            unsigned int w0l, w0u, w1l, w1u;
            half(b.node_lowers, first, a0x, a0y, a0z, w0l);
            half(b.node_uppers, first, b0x, b0y, b0z, w0u);
            half(b.node_lowers, second, a1x, a1y, a1z, w1l);
            half(b.node_uppers, second, b1x, b1y, b1z, w1u);
            float t0 = inf, t1 = inf;
            const bool h0 = wp::intersect_ray_aabb(org, rcp, wp::vec3(a0x, a0y, a0z), wp::vec3(b0x, b0y, b0z), t0) && !(t0 >= maxd);
            const bool h1 = wp::intersect_ray_aabb(org, rcp, wp::vec3(a1x, a1y, a1z), wp::vec3(b1x, b1y, b1z), t1) && !(t1 >= maxd);
            if (h0 && h1) {
                if (sp >= 32) {
                    over = 1;
                    goto done;
                }
                const bool near0 = t0 <= t1;
                stack[sp++] = near0 ? pack(w1l, w1u) : pack(w0l, w0u);
                node = near0 ? pack(w0l, w0u) : pack(w1l, w1u);
            } else if (h0) {
                node = pack(w0l, w0u);
            } else if (h1) {
                node = pack(w1l, w1u);
            } else {
                if (sp == 0)
                    goto done;
                node = stack[--sp];
            }
        }
        // a leaf: its triangles tested, the possible hits inserted in the slots
        const int first = (int)(node & 0x7fffffffu);
        const int second = (int)((node >> 31) & 0x7fffffffu);
        for (int pc = first; pc < second; ++pc) {
            const int prim = b.primitive_indices[pc];
            float ax, ay, az, na, bx, by, bz, n1, cx, cy, cz, n2;
            row(3 * prim, ax, ay, az, na);
            row(3 * prim + 1, bx, by, bz, n1);
            row(3 * prim + 2, cx, cy, cz, n2);
            const float px = e[1] * cz - e[2] * cy, py = e[2] * cx - e[0] * cz, pz = e[0] * cy - e[1] * cx;
            const float det = bx * px + by * py + bz * pz;
            const float tx = org[0] - ax, ty = org[1] - ay, tz = org[2] - az;
            const float U = tx * px + ty * py + tz * pz;
            const float qx = ty * bz - tz * by, qy = tz * bx - tx * bz, qz = tx * by - ty * bx;
            const float V = e[0] * qx + e[1] * qy + e[2] * qz;
            const float S = cx * qx + cy * qy + cz * qz;
            const float n12 = n1 * n2;
            const float g = ka * na + kb;
            const float gn = sq3 * g;
            const float ed = sq3 * ka * n12 + tiny;
            const float eU = gn * n2 + tiny, eV = gn * n1 + tiny, eS = g * n12 + tiny;
            const float eW = (ed + eU) + eV;
            float lo = -inf, hi = inf;
            bool sure = false;
            // a term beyond float32's range (inf, or NaN from inf - inf) rejects nothing: the
            // float64 test decides; so does a det within its bound (a grazing ray)
            const float W = (det - U) - V;
            const float z = (((U * 0.0f + V * 0.0f) + S * 0.0f) + det * 0.0f) + W * 0.0f;  // NaN unless all finite
            if (z == 0.0f && wp::abs(det) > ed) {
                if (cull != 0 && det < 0.0f)
                    continue;
                const float sg = det > 0.0f ? 1.0f : -1.0f;
                const float sU = sg * U, sV = sg * V, sW = sg * W;
                if (sU < -eU || sV < -eV || sW < -eW)
                    continue;
                const float t = S / det;
                const float et = (eS + wp::abs(t) * ed) / (wp::abs(det) - ed) + 1.0e-6f * wp::abs(t);
                if (t - et <= t + et) {
                    lo = t - et;
                    hi = t + et;
                    sure = sU > eU && sV > eV && sW > eW;
                }
            }
            if (lo > maxd)
                continue;
            if (sure && lo > m32 && hi < lim)
                maxd = wp::min(maxd, hi + m32);
            // the first free slot (or one whose hit starts beyond the limit)
#if CK_FILTER_SLOTS == 2
            if (c0 < 0 || l0 > maxd) {
                c0 = prim; l0 = lo;
            } else if (c1 < 0 || l1 > maxd) {
                c1 = prim; l1 = lo;
            } else {
                over = 1;
            }
#else
            {
                int k = 0;
                while (k < CK_FILTER_SLOTS && !(cs[k] < 0 || ls[k] > maxd))
                    ++k;
                if (k < CK_FILTER_SLOTS) {
                    cs[k] = prim; ls[k] = lo;
                } else {
                    over = 1;
                }
            }
#endif
        }
        if (sp == 0)
            break;
        node = stack[--sp];
    }
done:
    union { float f; int i; } m;
    m.f = maxd;
    // the slots whose hits start beyond the final limit emptied; then overflow, limit bits
#if CK_FILTER_SLOTS == 2
    if (c0 >= 0 && l0 > maxd)
        c0 = -1;
    if (c1 >= 0 && l1 > maxd)
        c1 = -1;
    return wp::vec4i(c0, c1, over, m.i);
#else
    wp::vec_t<CK_FILTER_SLOTS + 2, int> r;
    for (int k = 0; k < CK_FILTER_SLOTS; ++k)
        r[k] = (cs[k] >= 0 && ls[k] > maxd) ? -1 : cs[k];
    r[CK_FILTER_SLOTS] = over;
    r[CK_FILTER_SLOTS + 1] = m.i;
    return r;
#endif
#undef CK_FILTER_KA
#undef CK_FILTER_SLOTS
