/* A DynamicLoad plugin for the tests: one of each primitive the header
 * has, lit by a light it makes, each in a cell of a 4 x 4 grid. The test
 * writes the same requests inline and compares. */
#include <stddef.h>
#include <ri.h>

RtPointer ConvertParameters(RtString params) { (void)params; return NULL; }
RtVoid Free(RtPointer data) { (void)data; }

static void cell(int i) {
    RiTranslate(-0.75f + 0.5f * (float)(i % 4), 0.75f - 0.5f * (float)(i / 4), 0);
}

RtVoid Subdivide(RtPointer data, RtFloat detail) {
    (void)data; (void)detail;
    RtFloat intensity = 0.75f;
    RtPoint from = {0, 0, -1}, to = {0, 0, 0};
    RtLightHandle key = RiLightSource("distantlight", "intensity", (RtPointer)&intensity, "from", (RtPointer)from,
                                      "to", (RtPointer)to, RI_NULL);
    RtFloat amb = 0.25f;
    RtLightHandle fill = RiLightSource("ambientlight", "intensity", (RtPointer)&amb, RI_NULL);
    RtFloat kd = 1.0f;
    RiSurface("matte", "Kd", (RtPointer)&kd, RI_NULL);
    RtColor cs[4] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 0}};
    int i = 0;
    RiTransformBegin(); cell(i++); RiCone(0.25f, 0.2f, 360, "varying color Cs", (RtPointer)cs, RI_NULL); RiTransformEnd();
    RiTransformBegin(); cell(i++); RiRotate(90, 1, 0, 0); RiCylinder(0.2f, -0.2f, 0.2f, 270, RI_NULL); RiTransformEnd();
    RiTransformBegin(); cell(i++); RiDisk(0, 0.2f, 360, RI_NULL); RiTransformEnd();
    RiTransformBegin(); cell(i++); RiTorus(0.15f, 0.0625f, 0, 360, 360, RI_NULL); RiTransformEnd();
    RtPoint h1 = {0.2f, -0.1f, -0.1f}, h2 = {0.1f, 0.2f, 0.1f};
    RiTransformBegin(); cell(i++); RiHyperboloid(h1, h2, 360, RI_NULL); RiTransformEnd();
    RiTransformBegin(); cell(i++); RiParaboloid(0.2f, 0, 0.25f, 360, RI_NULL); RiTransformEnd();
    RtPoint quad[4] = {{-0.2f, -0.2f, 0}, {0.2f, -0.2f, 0}, {0.25f, 0.2f, 0}, {-0.2f, 0.2f, 0}};
    RiTransformBegin(); cell(i++); RiPolygon(4, RI_P, (RtPointer)quad, "varying color Cs", (RtPointer)cs, RI_NULL); RiTransformEnd();
    RtPoint ring[8] = {{-0.2f, -0.2f, 0}, {0.2f, -0.2f, 0}, {0.2f, 0.2f, 0}, {-0.2f, 0.2f, 0},
                       {-0.1f, -0.1f, 0}, {-0.1f, 0.1f, 0}, {0.1f, 0.1f, 0}, {0.1f, -0.1f, 0}};
    RtInt loops[2] = {4, 4};
    RiTransformBegin(); cell(i++); RiGeneralPolygon(2, loops, RI_P, (RtPointer)ring, RI_NULL); RiTransformEnd();
    RtPoint fan[5] = {{0, 0, 0}, {0.2f, 0, 0}, {0, 0.2f, 0}, {-0.2f, 0, 0}, {0, -0.2f, 0}};
    RtInt nv[3] = {3, 3, 3}, vi[9] = {0, 1, 2, 0, 2, 3, 0, 3, 4};
    RtFloat gray[3] = {0.25f, 0.5f, 1.0f};
    RiTransformBegin(); cell(i++);
    RiPointsPolygons(3, nv, vi, RI_P, (RtPointer)fan, "uniform float s", (RtPointer)gray, RI_NULL);
    RiTransformEnd();
    RtInt np[1] = {2}, nl[2] = {4, 4};
    RtInt ri[8] = {0, 1, 2, 3, 4, 5, 6, 7};
    RiTransformBegin(); cell(i++); RiPointsGeneralPolygons(1, np, nl, ri, RI_P, (RtPointer)ring, RI_NULL); RiTransformEnd();
    RtPoint bil[4] = {{-0.2f, -0.2f, 0}, {0.2f, -0.2f, 0.1f}, {-0.2f, 0.2f, 0.1f}, {0.2f, 0.2f, 0}};
    RiTransformBegin(); cell(i++); RiPatch(RI_BILINEAR, RI_P, (RtPointer)bil, RI_NULL); RiTransformEnd();
    /* A bicubic mesh of 5 x 4 vertices in Catmull-Rom (step 1): 2 x 1
     * patches, so 3 x 2 varying colours. */
    RtPoint mesh[20];
    for (int v = 0; v < 4; v++)
        for (int u = 0; u < 5; u++) {
            mesh[v * 5 + u][0] = -0.3f + 0.15f * (float)u;
            mesh[v * 5 + u][1] = -0.3f + 0.2f * (float)v;
            mesh[v * 5 + u][2] = ((u + v) % 2) ? 0.0625f : 0;
        }
    RtColor mcs[6] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 0}, {0, 1, 1}, {1, 0, 1}};
    RiAttributeBegin(); cell(i++);
    RiBasis(RiCatmullRomBasis, RI_CATMULLROMSTEP, RiCatmullRomBasis, RI_CATMULLROMSTEP);
    RiPatchMesh(RI_BICUBIC, 5, RI_NONPERIODIC, 4, RI_NONPERIODIC, RI_P, (RtPointer)mesh, "varying color Cs", (RtPointer)mcs, RI_NULL);
    /* Cubic curves in the same basis: 6 vertices, 3 segments, 4 widths. */
    RtPoint cv[6] = {{-0.2f, -0.2f, 0}, {-0.2f, -0.2f, 0}, {0.2f, -0.1f, 0}, {-0.2f, 0.1f, 0}, {0.2f, 0.2f, 0}, {0.2f, 0.2f, 0}};
    RtInt ncv[1] = {6};
    RtFloat widths[4] = {0.02f, 0.04f, 0.04f, 0.02f};
    RiTranslate(-1.5f, -0.5f, -0.5f);
    RiCurves(RI_CUBIC, 1, ncv, RI_NONPERIODIC, RI_P, (RtPointer)cv, RI_WIDTH, (RtPointer)widths, RI_NULL);
    RiAttributeEnd();
    i++;
    RtFloat knots[8] = {0, 0, 0, 0, 1, 1, 1, 1};
    RtPoint nurb[16];
    for (int v = 0; v < 4; v++)
        for (int u = 0; u < 4; u++) {
            nurb[v * 4 + u][0] = -0.2f + 0.125f * (float)u;
            nurb[v * 4 + u][1] = -0.2f + 0.125f * (float)v;
            nurb[v * 4 + u][2] = (u == 1 || u == 2) && (v == 1 || v == 2) ? -0.125f : 0;
        }
    RiTransformBegin(); cell(i++); RiNuPatch(4, 4, knots, 0, 1, 4, 4, knots, 0, 1, RI_P, (RtPointer)nurb, RI_NULL); RiTransformEnd();
    RtPoint pts[3] = {{-0.1f, 0, 0}, {0, 0.1f, 0}, {0.1f, 0, 0}};
    RtFloat cw = 0.05f;
    RiTransformBegin(); cell(i++); RiPoints(3, RI_P, (RtPointer)pts, RI_CONSTANTWIDTH, (RtPointer)&cw, RI_NULL); RiTransformEnd();
    RiAttributeBegin(); cell(i++);
    RiIlluminate(key, 0);
    RiSphere(0.2f, -0.2f, 0.2f, 360, RI_NULL);
    RiAttributeEnd();
    (void)fill;
}
