/*
 * ri.h -- the RenderMan Interface C binding for lichtspiel's
 * Procedural "DynamicLoad" plugins.
 *
 * A plugin is a shared library that defines, as RISpec 3.2 (5.7) says,
 *
 *     RtPointer ConvertParameters(RtString paramstr);
 *     RtVoid    Subdivide(RtPointer data, RtFloat detail);
 *     RtVoid    Free(RtPointer data);
 *
 * and makes geometry in Subdivide with the Ri calls below. Build it with
 *
 *     cc -shared -fPIC -I "$(python -c 'import lichtspiel; print(lichtspiel.include_dir())')" \
 *        -o myproc.so myproc.c
 *
 * and name it in RIB:  Procedural "DynamicLoad" ["myproc" "params"] [bound]
 * (rendered with --allow-procedurals).
 *
 * The Ri calls are not symbols the plugin links against: each goes through
 * a table of functions that the renderer hands the plugin when it loads it
 * (LsRiApiPointer below), so a plugin needs nothing but this header.
 * Only the requests declared here are available to plugins.
 */
#ifndef LICHTSPIEL_RI_H
#define LICHTSPIEL_RI_H

#include <stdarg.h>
#include <stdlib.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef short RtBoolean;
typedef int RtInt;
typedef float RtFloat;
typedef char *RtToken;
typedef char *RtString;
typedef void *RtPointer;
typedef void RtVoid;
typedef RtFloat RtColor[3];
typedef RtFloat RtPoint[3];
typedef RtFloat RtMatrix[4][4];
typedef RtFloat RtBasis[4][4];
typedef RtFloat RtBound[6];
typedef RtPointer RtLightHandle;
typedef RtPointer RtObjectHandle;
typedef RtVoid (*RtProcSubdivFunc)(RtPointer, RtFloat);
typedef RtVoid (*RtProcFreeFunc)(RtPointer);
typedef RtVoid (*RtArchiveCallback)(RtToken, char *, ...);

#define RI_FALSE 0
#define RI_TRUE 1
#define RI_INFINITY 1.0e38f
#define RI_EPSILON 1.0e-10f
#define RI_NULL ((RtToken)0)

#define RI_BILINEAR "bilinear"
#define RI_BICUBIC "bicubic"
#define RI_LINEAR "linear"
#define RI_CUBIC "cubic"
#define RI_PERIODIC "periodic"
#define RI_NONPERIODIC "nonperiodic"
#define RI_P "P"
#define RI_PZ "Pz"
#define RI_PW "Pw"
#define RI_N "N"
#define RI_NP "Np"
#define RI_CS "Cs"
#define RI_OS "Os"
#define RI_S "s"
#define RI_T "t"
#define RI_ST "st"
#define RI_WIDTH "width"
#define RI_CONSTANTWIDTH "constantwidth"
#define RI_INSIDE "inside"
#define RI_OUTSIDE "outside"
#define RI_LH "lh"
#define RI_RH "rh"

/* The basis matrices of RISpec 3.2, 5.6 (one copy per file; fine). */
#define LS_RI_UNUSED __attribute__((unused))
static const RtBasis RiBezierBasis LS_RI_UNUSED = {{-1, 3, -3, 1}, {3, -6, 3, 0}, {-3, 3, 0, 0}, {1, 0, 0, 0}};
static const RtBasis RiBSplineBasis LS_RI_UNUSED = {{-1.0f / 6, 0.5f, -0.5f, 1.0f / 6},
                                       {0.5f, -1, 0.5f, 0},
                                       {-0.5f, 0, 0.5f, 0},
                                       {1.0f / 6, 2.0f / 3, 1.0f / 6, 0}};
static const RtBasis RiCatmullRomBasis LS_RI_UNUSED = {{-0.5f, 1.5f, -1.5f, 0.5f},
                                          {1, -2.5f, 2, -0.5f},
                                          {-0.5f, 0, 0.5f, 0},
                                          {0, 1, 0, 0}};
static const RtBasis RiHermiteBasis LS_RI_UNUSED = {{2, 1, -2, 1}, {-3, -2, 3, -1}, {0, 1, 0, 0}, {1, 0, 0, 0}};
static const RtBasis RiPowerBasis LS_RI_UNUSED = {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}};
#define RI_BEZIERSTEP 3
#define RI_BSPLINESTEP 1
#define RI_CATMULLROMSTEP 1
#define RI_HERMITESTEP 2
#define RI_POWERSTEP 4

/* The renderer's side. The order and types of the fields are an ABI
 * shared with the renderer: append only. */
typedef struct LsRiApi {
    int version;
    RtVoid (*AttributeBegin)(void);
    RtVoid (*AttributeEnd)(void);
    RtVoid (*TransformBegin)(void);
    RtVoid (*TransformEnd)(void);
    RtVoid (*Identity)(void);
    RtVoid (*Transform)(RtMatrix);
    RtVoid (*ConcatTransform)(RtMatrix);
    RtVoid (*Translate)(RtFloat, RtFloat, RtFloat);
    RtVoid (*Rotate)(RtFloat, RtFloat, RtFloat, RtFloat);
    RtVoid (*Scale)(RtFloat, RtFloat, RtFloat);
    RtVoid (*Skew)(RtFloat, RtFloat, RtFloat, RtFloat, RtFloat, RtFloat, RtFloat);
    RtVoid (*CoordinateSystem)(RtToken);
    RtVoid (*CoordSysTransform)(RtToken);
    RtVoid (*Color)(RtColor);
    RtVoid (*Opacity)(RtColor);
    RtVoid (*ShadingRate)(RtFloat);
    RtVoid (*Sides)(RtInt);
    RtVoid (*Orientation)(RtToken);
    RtVoid (*ReverseOrientation)(void);
    RtVoid (*Matte)(RtBoolean);
    RtVoid (*Basis)(RtBasis, RtInt, RtBasis, RtInt);
    RtToken (*Declare)(char *, char *);
    RtVoid (*Illuminate)(RtLightHandle, RtBoolean);
    RtObjectHandle (*ObjectBegin)(void);
    RtVoid (*ObjectEnd)(void);
    RtVoid (*ObjectInstance)(RtObjectHandle);
    RtVoid (*AttributeV)(RtToken, RtInt, RtToken[], RtPointer[]);
    RtVoid (*SurfaceV)(RtToken, RtInt, RtToken[], RtPointer[]);
    RtVoid (*DisplacementV)(RtToken, RtInt, RtToken[], RtPointer[]);
    RtVoid (*AtmosphereV)(RtToken, RtInt, RtToken[], RtPointer[]);
    RtLightHandle (*LightSourceV)(RtToken, RtInt, RtToken[], RtPointer[]);
    RtVoid (*SphereV)(RtFloat, RtFloat, RtFloat, RtFloat, RtInt, RtToken[], RtPointer[]);
    RtVoid (*ConeV)(RtFloat, RtFloat, RtFloat, RtInt, RtToken[], RtPointer[]);
    RtVoid (*CylinderV)(RtFloat, RtFloat, RtFloat, RtFloat, RtInt, RtToken[], RtPointer[]);
    RtVoid (*HyperboloidV)(RtPoint, RtPoint, RtFloat, RtInt, RtToken[], RtPointer[]);
    RtVoid (*ParaboloidV)(RtFloat, RtFloat, RtFloat, RtFloat, RtInt, RtToken[], RtPointer[]);
    RtVoid (*DiskV)(RtFloat, RtFloat, RtFloat, RtInt, RtToken[], RtPointer[]);
    RtVoid (*TorusV)(RtFloat, RtFloat, RtFloat, RtFloat, RtFloat, RtInt, RtToken[], RtPointer[]);
    RtVoid (*PolygonV)(RtInt, RtInt, RtToken[], RtPointer[]);
    RtVoid (*GeneralPolygonV)(RtInt, RtInt[], RtInt, RtToken[], RtPointer[]);
    RtVoid (*PointsPolygonsV)(RtInt, RtInt[], RtInt[], RtInt, RtToken[], RtPointer[]);
    RtVoid (*PointsGeneralPolygonsV)(RtInt, RtInt[], RtInt[], RtInt[], RtInt, RtToken[], RtPointer[]);
    RtVoid (*PatchV)(RtToken, RtInt, RtToken[], RtPointer[]);
    RtVoid (*PointsV)(RtInt, RtInt, RtToken[], RtPointer[]);
    RtVoid (*CurvesV)(RtToken, RtInt, RtInt[], RtToken, RtInt, RtToken[], RtPointer[]);
    RtVoid (*PatchMeshV)(RtToken, RtInt, RtToken, RtInt, RtToken, RtInt, RtToken[], RtPointer[]);
    RtVoid (*NuPatchV)(RtInt, RtInt, RtFloat[], RtFloat, RtFloat, RtInt, RtInt, RtFloat[], RtFloat, RtFloat,
                       RtInt, RtToken[], RtPointer[]);
    RtVoid (*ReadArchiveV)(RtToken, RtArchiveCallback, RtInt, RtToken[], RtPointer[]);
    RtVoid (*Procedural)(RtPointer, RtBound, RtProcSubdivFunc, RtProcFreeFunc);
    RtProcSubdivFunc ProcDelayedReadArchive;
    RtProcSubdivFunc ProcRunProgram;
    RtProcSubdivFunc ProcDynamicLoad;
} LsRiApi;

/* Set by the renderer when it loads the plugin. */
__attribute__((weak)) const LsRiApi *LsRiApiPointer = 0;

#define RiProcDelayedReadArchive (LsRiApiPointer->ProcDelayedReadArchive)
#define RiProcRunProgram (LsRiApiPointer->ProcRunProgram)
#define RiProcDynamicLoad (LsRiApiPointer->ProcDynamicLoad)

/* Frees the data of the built-in procedurals: a malloc'ed RtString[]. */
static inline RtVoid RiProcFree(RtPointer data) { free(data); }

/* Gathers a RI_NULL-ended token/value list into arrays. */
#define LS_RI_MAXPARAMS 64
#define LS_RI_GATHER(last, n, tokens, values)                          \
    RtToken tokens[LS_RI_MAXPARAMS];                                  \
    RtPointer values[LS_RI_MAXPARAMS];                                \
    RtInt n = 0;                                                      \
    do {                                                              \
        va_list ap_;                                                  \
        va_start(ap_, last);                                          \
        RtToken t_;                                                   \
        while ((t_ = va_arg(ap_, RtToken)) != RI_NULL && n < LS_RI_MAXPARAMS) { \
            tokens[n] = t_;                                           \
            values[n] = va_arg(ap_, RtPointer);                       \
            n++;                                                      \
        }                                                             \
        va_end(ap_);                                                  \
    } while (0)

static inline RtVoid RiAttributeBegin(void) { LsRiApiPointer->AttributeBegin(); }
static inline RtVoid RiAttributeEnd(void) { LsRiApiPointer->AttributeEnd(); }
static inline RtVoid RiTransformBegin(void) { LsRiApiPointer->TransformBegin(); }
static inline RtVoid RiTransformEnd(void) { LsRiApiPointer->TransformEnd(); }
static inline RtVoid RiIdentity(void) { LsRiApiPointer->Identity(); }
static inline RtVoid RiTransform(RtMatrix m) { LsRiApiPointer->Transform(m); }
static inline RtVoid RiConcatTransform(RtMatrix m) { LsRiApiPointer->ConcatTransform(m); }
static inline RtVoid RiTranslate(RtFloat x, RtFloat y, RtFloat z) { LsRiApiPointer->Translate(x, y, z); }
static inline RtVoid RiRotate(RtFloat a, RtFloat x, RtFloat y, RtFloat z) { LsRiApiPointer->Rotate(a, x, y, z); }
static inline RtVoid RiScale(RtFloat x, RtFloat y, RtFloat z) { LsRiApiPointer->Scale(x, y, z); }
static inline RtVoid RiSkew(RtFloat a, RtFloat x1, RtFloat y1, RtFloat z1, RtFloat x2, RtFloat y2, RtFloat z2) {
    LsRiApiPointer->Skew(a, x1, y1, z1, x2, y2, z2);
}
static inline RtVoid RiCoordinateSystem(RtToken s) { LsRiApiPointer->CoordinateSystem(s); }
static inline RtVoid RiCoordSysTransform(RtToken s) { LsRiApiPointer->CoordSysTransform(s); }
static inline RtVoid RiColor(RtColor c) { LsRiApiPointer->Color(c); }
static inline RtVoid RiOpacity(RtColor c) { LsRiApiPointer->Opacity(c); }
static inline RtVoid RiShadingRate(RtFloat r) { LsRiApiPointer->ShadingRate(r); }
static inline RtVoid RiSides(RtInt n) { LsRiApiPointer->Sides(n); }
static inline RtVoid RiOrientation(RtToken o) { LsRiApiPointer->Orientation(o); }
static inline RtVoid RiReverseOrientation(void) { LsRiApiPointer->ReverseOrientation(); }
static inline RtVoid RiMatte(RtBoolean on) { LsRiApiPointer->Matte(on); }
static inline RtVoid RiBasis(const RtBasis u, RtInt us, const RtBasis v, RtInt vs) {
    LsRiApiPointer->Basis((RtFloat(*)[4])u, us, (RtFloat(*)[4])v, vs);
}
static inline RtToken RiDeclare(char *name, char *decl) { return LsRiApiPointer->Declare(name, decl); }
static inline RtVoid RiIlluminate(RtLightHandle h, RtBoolean on) { LsRiApiPointer->Illuminate(h, on); }
static inline RtObjectHandle RiObjectBegin(void) { return LsRiApiPointer->ObjectBegin(); }
static inline RtVoid RiObjectEnd(void) { LsRiApiPointer->ObjectEnd(); }
static inline RtVoid RiObjectInstance(RtObjectHandle h) { LsRiApiPointer->ObjectInstance(h); }
static inline RtVoid RiProcedural(RtPointer data, RtBound b, RtProcSubdivFunc s, RtProcFreeFunc f) {
    LsRiApiPointer->Procedural(data, b, s, f);
}

#define LS_RI_SHADERLIKE(Name)                                                          \
    static inline RtVoid Ri##Name##V(RtToken name, RtInt n, RtToken t[], RtPointer v[]) { \
        LsRiApiPointer->Name##V(name, n, t, v);                                        \
    }                                                                                   \
    static inline RtVoid Ri##Name(RtToken name, ...) {                                  \
        LS_RI_GATHER(name, n, t, v);                                                    \
        LsRiApiPointer->Name##V(name, n, t, v);                                        \
    }
LS_RI_SHADERLIKE(Attribute)
LS_RI_SHADERLIKE(Surface)
LS_RI_SHADERLIKE(Displacement)
LS_RI_SHADERLIKE(Atmosphere)
LS_RI_SHADERLIKE(Patch)
#undef LS_RI_SHADERLIKE

static inline RtLightHandle RiLightSourceV(RtToken name, RtInt n, RtToken t[], RtPointer v[]) {
    return LsRiApiPointer->LightSourceV(name, n, t, v);
}
static inline RtLightHandle RiLightSource(RtToken name, ...) {
    LS_RI_GATHER(name, n, t, v);
    return LsRiApiPointer->LightSourceV(name, n, t, v);
}
static inline RtVoid RiSphereV(RtFloat r, RtFloat z0, RtFloat z1, RtFloat tm, RtInt n, RtToken t[], RtPointer v[]) {
    LsRiApiPointer->SphereV(r, z0, z1, tm, n, t, v);
}
static inline RtVoid RiSphere(RtFloat r, RtFloat z0, RtFloat z1, RtFloat tm, ...) {
    LS_RI_GATHER(tm, n, t, v);
    LsRiApiPointer->SphereV(r, z0, z1, tm, n, t, v);
}
static inline RtVoid RiConeV(RtFloat h, RtFloat r, RtFloat tm, RtInt n, RtToken t[], RtPointer v[]) {
    LsRiApiPointer->ConeV(h, r, tm, n, t, v);
}
static inline RtVoid RiCone(RtFloat h, RtFloat r, RtFloat tm, ...) {
    LS_RI_GATHER(tm, n, t, v);
    LsRiApiPointer->ConeV(h, r, tm, n, t, v);
}
static inline RtVoid RiCylinderV(RtFloat r, RtFloat z0, RtFloat z1, RtFloat tm, RtInt n, RtToken t[], RtPointer v[]) {
    LsRiApiPointer->CylinderV(r, z0, z1, tm, n, t, v);
}
static inline RtVoid RiCylinder(RtFloat r, RtFloat z0, RtFloat z1, RtFloat tm, ...) {
    LS_RI_GATHER(tm, n, t, v);
    LsRiApiPointer->CylinderV(r, z0, z1, tm, n, t, v);
}
static inline RtVoid RiHyperboloidV(RtPoint p1, RtPoint p2, RtFloat tm, RtInt n, RtToken t[], RtPointer v[]) {
    LsRiApiPointer->HyperboloidV(p1, p2, tm, n, t, v);
}
static inline RtVoid RiHyperboloid(RtPoint p1, RtPoint p2, RtFloat tm, ...) {
    LS_RI_GATHER(tm, n, t, v);
    LsRiApiPointer->HyperboloidV(p1, p2, tm, n, t, v);
}
static inline RtVoid RiParaboloidV(RtFloat r, RtFloat z0, RtFloat z1, RtFloat tm, RtInt n, RtToken t[], RtPointer v[]) {
    LsRiApiPointer->ParaboloidV(r, z0, z1, tm, n, t, v);
}
static inline RtVoid RiParaboloid(RtFloat r, RtFloat z0, RtFloat z1, RtFloat tm, ...) {
    LS_RI_GATHER(tm, n, t, v);
    LsRiApiPointer->ParaboloidV(r, z0, z1, tm, n, t, v);
}
static inline RtVoid RiDiskV(RtFloat h, RtFloat r, RtFloat tm, RtInt n, RtToken t[], RtPointer v[]) {
    LsRiApiPointer->DiskV(h, r, tm, n, t, v);
}
static inline RtVoid RiDisk(RtFloat h, RtFloat r, RtFloat tm, ...) {
    LS_RI_GATHER(tm, n, t, v);
    LsRiApiPointer->DiskV(h, r, tm, n, t, v);
}
static inline RtVoid RiTorusV(RtFloat a, RtFloat b, RtFloat p0, RtFloat p1, RtFloat tm, RtInt n, RtToken t[], RtPointer v[]) {
    LsRiApiPointer->TorusV(a, b, p0, p1, tm, n, t, v);
}
static inline RtVoid RiTorus(RtFloat a, RtFloat b, RtFloat p0, RtFloat p1, RtFloat tm, ...) {
    LS_RI_GATHER(tm, n, t, v);
    LsRiApiPointer->TorusV(a, b, p0, p1, tm, n, t, v);
}
static inline RtVoid RiPolygonV(RtInt nv, RtInt n, RtToken t[], RtPointer v[]) { LsRiApiPointer->PolygonV(nv, n, t, v); }
static inline RtVoid RiPolygon(RtInt nv, ...) {
    LS_RI_GATHER(nv, n, t, v);
    LsRiApiPointer->PolygonV(nv, n, t, v);
}
static inline RtVoid RiGeneralPolygonV(RtInt nl, RtInt nv[], RtInt n, RtToken t[], RtPointer v[]) {
    LsRiApiPointer->GeneralPolygonV(nl, nv, n, t, v);
}
static inline RtVoid RiGeneralPolygon(RtInt nl, RtInt nv[], ...) {
    LS_RI_GATHER(nv, n, t, v);
    LsRiApiPointer->GeneralPolygonV(nl, nv, n, t, v);
}
static inline RtVoid RiPointsPolygonsV(RtInt np, RtInt nv[], RtInt vi[], RtInt n, RtToken t[], RtPointer v[]) {
    LsRiApiPointer->PointsPolygonsV(np, nv, vi, n, t, v);
}
static inline RtVoid RiPointsPolygons(RtInt np, RtInt nv[], RtInt vi[], ...) {
    LS_RI_GATHER(vi, n, t, v);
    LsRiApiPointer->PointsPolygonsV(np, nv, vi, n, t, v);
}
static inline RtVoid RiPointsGeneralPolygonsV(RtInt np, RtInt nl[], RtInt nv[], RtInt vi[], RtInt n, RtToken t[], RtPointer v[]) {
    LsRiApiPointer->PointsGeneralPolygonsV(np, nl, nv, vi, n, t, v);
}
static inline RtVoid RiPointsGeneralPolygons(RtInt np, RtInt nl[], RtInt nv[], RtInt vi[], ...) {
    LS_RI_GATHER(vi, n, t, v);
    LsRiApiPointer->PointsGeneralPolygonsV(np, nl, nv, vi, n, t, v);
}
static inline RtVoid RiPointsV(RtInt np, RtInt n, RtToken t[], RtPointer v[]) { LsRiApiPointer->PointsV(np, n, t, v); }
static inline RtVoid RiPoints(RtInt np, ...) {
    LS_RI_GATHER(np, n, t, v);
    LsRiApiPointer->PointsV(np, n, t, v);
}
static inline RtVoid RiCurvesV(RtToken type, RtInt nc, RtInt nv[], RtToken wrap, RtInt n, RtToken t[], RtPointer v[]) {
    LsRiApiPointer->CurvesV(type, nc, nv, wrap, n, t, v);
}
static inline RtVoid RiCurves(RtToken type, RtInt nc, RtInt nv[], RtToken wrap, ...) {
    LS_RI_GATHER(wrap, n, t, v);
    LsRiApiPointer->CurvesV(type, nc, nv, wrap, n, t, v);
}
static inline RtVoid RiPatchMeshV(RtToken type, RtInt nu, RtToken uw, RtInt nv, RtToken vw, RtInt n, RtToken t[], RtPointer v[]) {
    LsRiApiPointer->PatchMeshV(type, nu, uw, nv, vw, n, t, v);
}
static inline RtVoid RiPatchMesh(RtToken type, RtInt nu, RtToken uw, RtInt nv, RtToken vw, ...) {
    LS_RI_GATHER(vw, n, t, v);
    LsRiApiPointer->PatchMeshV(type, nu, uw, nv, vw, n, t, v);
}
static inline RtVoid RiNuPatchV(RtInt nu, RtInt uo, RtFloat uk[], RtFloat umin, RtFloat umax, RtInt nv, RtInt vo,
                                RtFloat vk[], RtFloat vmin, RtFloat vmax, RtInt n, RtToken t[], RtPointer v[]) {
    LsRiApiPointer->NuPatchV(nu, uo, uk, umin, umax, nv, vo, vk, vmin, vmax, n, t, v);
}
static inline RtVoid RiNuPatch(RtInt nu, RtInt uo, RtFloat uk[], RtFloat umin, RtFloat umax, RtInt nv, RtInt vo,
                               RtFloat vk[], RtFloat vmin, RtFloat vmax, ...) {
    LS_RI_GATHER(vmax, n, t, v);
    LsRiApiPointer->NuPatchV(nu, uo, uk, umin, umax, nv, vo, vk, vmin, vmax, n, t, v);
}
static inline RtVoid RiReadArchiveV(RtToken name, RtArchiveCallback cb, RtInt n, RtToken t[], RtPointer v[]) {
    LsRiApiPointer->ReadArchiveV(name, cb, n, t, v);
}
static inline RtVoid RiReadArchive(RtToken name, RtArchiveCallback cb, ...) {
    LS_RI_GATHER(cb, n, t, v);
    LsRiApiPointer->ReadArchiveV(name, cb, n, t, v);
}

#ifdef __cplusplus
}
#endif
#endif
