/* elastori.h - interactive form finding of elastic origami - v0.7.6
   Single-file C99 library (libc and libm only; CBLAS optional). MIT licence at the end.

   WHAT IT DOES
     A triangulated sheet whose hinges are angular springs, held in equilibrium by force
     densities on its bars (every edge keeps its rest length), with pin supports whose
     positions are unknowns (T. Tachi, "Interactive Form-Finding of Elastic Origami").
     Each frame the library projects the user's drag onto the tangent space of the
     constraint manifold with a generalized inverse and corrects the result with a
     minimum-norm Newton-Raphson iteration, so every returned state is an exact
     equilibrium (to the tolerance) with its support reactions.

   USAGE
     In exactly one C or C++ file:
         #define ELASTORI_IMPLEMENTATION
         #include "elastori.h"
     Elsewhere just #include "elastori.h".

         elastori_scene_params sp = {ELASTORI_SCENE_MIURA, 4, 4};      (zeros mean defaults)
         ... elastori_scene_counts / elastori_scene_generate fill an elastori_model_desc ...
         elastori_model *m;
         if (elastori_model_create(&desc, NULL, &m, &err) != ELASTORI_OK) puts(err.message);
         elastori_set_support(m, 0, 1);
         elastori_set_drag(m, 12, target_xyz);
         for (;;) { elastori_step(m, NULL, &info); elastori_get_positions(m, xyz); }
     examples/host_loop.c is the complete version of this snippet.

   CONFIGURATION (define before including the implementation)
     ELASTORI_FLOAT       real type is float (default double). Every public real is elastori_real.
                          The object code's names are elastorif_: a float and a double build (one
                          translation unit each) link into one program.
     ELASTORI_STATIC      all functions static (private copy per translation unit).
     ELASTORI_USE_BLAS    the dense back-end's reflector kernels call CBLAS (?gemv, ?ger).
     ELASTORI_SQRT, ELASTORI_FABS, ELASTORI_ATAN2, ELASTORI_SIN, ELASTORI_COS, ELASTORI_TAN, ELASTORI_LOG
                          replace the libm calls (e.g. with a host's own).
     ELASTORI_ASSERT(x)   checks of the library's own invariants (default: no-op).
     ELASTORI_NO_FOLD     leaves out FOLD and OBJ I/O.
     ELASTORI_NO_STDIO    no <stdio.h>: messages use a small built-in formatter (implies NO_FOLD).
     ELASTORI_NO_MALLOC   no <stdlib.h>: models live in caller buffers (model_init), a NULL
                          allocator fails with OUT_OF_MEMORY (implies NO_FOLD). With all three the
                          library needs only libm and memcpy/memset (microcontrollers).

   BACK-ENDS (elastori_model_desc.solver)
     AUTO    the zero default: DENSE up to 6 vertices, SPARSE above (CG without a heap).
     DENSE   complete orthogonal decomposition of C: tiny models, the reference, exact rank and
             stability queries.
     SPARSE  supernodal LDL^T of the quasi-definite KKT matrix in nested-dissection order,
             kept across frames as the refinement's preconditioner: the fastest from 8 vertices.
     CG      matrix-free Krylov solves with the Jacobian's local blocks: least memory.

   MEMORY
     Nothing is allocated after creation; elastori_step never allocates. Either
       - elastori_model_size() gives a byte count (dense and CG: an upper bound computed from
         the mesh; sparse: the exact size, found by building the model once with malloc) and
         elastori_model_init() builds the model inside your buffer (8-byte aligned), or
       - elastori_model_create() takes an elastori_allocator (NULL: malloc/free) with a user
         context, and allocates exactly what the model uses.
     elastori_model_memory() reports the bytes a model uses. There is no global state: models
     are independent and may live in different threads.

   ERRORS
     Functions return elastori_result. Creation functions fill an optional elastori_error
     with a message naming the input and position at fault; later calls leave their message
     in elastori_model_error(). The library never aborts and never prints. A failed call
     leaves the model (or your buffer) as it was, or hands back nothing.
     The outcome of a frame (converged; a limit reached: max Newton, max iterations, time;
     stalled; undone; infeasible; non-finite) is not an error: it is elastori_info.status.

   MODEL, CONVENTIONS AND UNITS
     Vertices (2D or 3D), faces (polygons, counter-clockwise seen from their normal side).
     Polygons are fan-triangulated from their first corner; the added diagonals are bending
     edges. Edge kinds: BOUNDARY (one triangle), CREASE (polygon side; default stiffness 0 =
     free), BENDING (added diagonal; default stiffness 1) and RIGID (its fold angle is held at
     the rest angle by a constraint, its moment an unknown: rigid panels make a rigid-origami
     simulator). Angles are in degrees in the FOLD convention: valley positive, flat 0.
     Hinge moment M = -k (l / hbar) (rho - rho0), hbar the harmonic mean of the two triangle
     heights over the edge at rest (paper eq. 4); bending energy E = sum k l/hbar (rho-rho0)^2/2.
     Unknowns z = (x, w, mu): positions, one force density per edge, one moment per rigid hinge.
     Equations: equilibrium F_u = B_u + sum_v w_uv (x_v - x_u) = 0 at every vertex that is not a
     support, (|x_v - x_u|^2 - l0^2)/2 = 0 on every edge, x_u = p at anchors, rho = rho0 at rigid
     hinges. Reaction at a support u: R_u = -F_u.
     Units: positions in yours; stiffness k in moment units (force x length per radian); force
     densities w in force per length; reactions in force.
     Internally x is measured in mean rest edge lengths lbar from the rest centroid, k in units of
     kref (the mean positive stiffness at creation, 1 if none), and the force-density scale s
     (settings) sets the metric of the projection: the projection is Euclidean in
     (x / lbar, s w lbar^2 / kref, s mu / kref). Smaller s: force densities are cheaper to
     change, so the sheet follows the drag more closely (paper section 6).

   REVISION HISTORY
     0.7.6  the energy's matrix (folds off the flat sheet, the sparse stability count) factored by
            the KKT factor's supernodal code: BoxPleatPyramid folded to 25 % in 10 s, not 19.
     0.7.5  two workers also share the Jacobian's and the residual's hinge terms and the top
            supernodes' updates from both subtrees (a two-worker Miura 32x32 frame 3-7 % shorter).
     0.7.4  drags that start on a flat sheet make a rank decision in each sparse step (the flat
            filter): a flat Miura dragged by small steps converges every frame.
     0.7.3  drags from a singular root to a singular root (a flat sheet's) solve by their own
            sparse rules: eps held at its bottom rung, a stale solve kept at the fresh one's
            floor, slow solves stopped at 1e-3 (flat-sheet drags about twice as fast).
     0.7.2  the sparse back-end counts negative curvature (elastori_stability, info and the fold's
            check of each continuation step); the step after the flat start predicted from the
            second-order shape; the equilibrated Newton sparse on the sparse back-end; Newton's
            doubled step after one quarter-cutting step (double; float after two).
     0.7.1  sparse solves asked for more than rounding allows stop at the floor (float frames
            a half to a third of the refinement steps, faster than double at every size).
     0.7.0  host parallelism: desc worker_count, enqueue_task, finish_task, user_task_context (the
            sparse back-end's factorization and solves on two workers); the equilibrium's
            rounding floor counts the stored positions' rounding (float frames converge on wide
            sheets).
     0.6.1  the API tiered, everyday calls first; settings fields grouped by what they govern
            (set them by name); the back-ends behind one table; the matrix-free back-end's
            Krylov vectors in storage of their own (its model 1.6 KiB a vertex instead of 1.4).
     0.6.0  statuses: BUDGET_SPENT split into MAX_NEWTON, MAX_ITERATIONS, TIME_LIMIT, STALLED
            and UNDONE (values from 1 on; INFEASIBLE is now 6, NON_FINITE 7); actuate builds
            the rigid state of targets that close; fold_write / obj_write (write_fold and
            write_obj remain as macros); clear_support; the sparse K stored once.
     0.5.0  AUTO back-end as the zero default (DENSE is now 1, SPARSE 2, CG 3); the sparse
            rank; Newton's doubled step at singular roots (flat-sheet drags converge); the sparse
            second-order start finished by Newton on its KKT conditions.
     0.4.0  folding on the sparse back-end by a Cholesky of the energy's Hessian on the vertex
            graph, and the second-order start in sparse form (flat sheets of any size).
     0.3.0  folding off the flat sheet from a second-order start; convergence down to the
            rounding floor of the forces; desc flat_start.
     0.2.0  folding from the flat sheet by energy descent; stability counts; fixed pins; rest
            angles from the start state; locale-independent FOLD output; NULL-safe API; linear
            mesh checks; float and double in one program.
     0.1.0  model, generators, residual and exact Jacobian; dense, sparse and matrix-free
            back-ends; stepping; folding to targets; FOLD and OBJ I/O.
*/
#ifndef ELASTORI_H
#define ELASTORI_H

#ifdef ELASTORI_FLOAT
/* The float build's names: every function, and every type whose layout depends on the real
   type, is elastorif_ in the object code, so that a float and a double build (one translation
   unit each) link into one program. Callers write the elastori_ names either way. */
#define elastori__arena elastorif__arena
#define elastori__axpy_batch elastorif__axpy_batch
#define elastori__backend elastorif__backend
#define elastori__blocks_job elastorif__blocks_job
#define elastori__cg elastorif__cg
#define elastori__counts elastorif__counts
#define elastori__flat_start elastorif__flat_start
#define elastori__sp_job elastorif__sp_job
#define elastori__forces_job elastorif__forces_job
#define elastori__frame elastorif__frame
#define elastori__half elastorif__half
#define elastori__hinge elastorif__hinge
#define elastori__json elastorif__json
#define elastori__nd_ctx elastorif__nd_ctx
#define elastori__out elastorif__out
#define elastori__pattern_ctx elastorif__pattern_ctx
#define elastori__picked elastorif__picked
#define elastori__qr elastorif__qr
#define elastori__triplets elastorif__triplets
#define elastori__sparse elastorif__sparse
#define elastori__sp_work elastorif__sp_work
#define elastori__sparse_start elastorif__sparse_start
#define elastori__topology elastorif__topology
#define elastori__vchol elastorif__vchol
#define elastori__vec elastorif__vec
#define elastori_active_hinge_count elastorif_active_hinge_count
#define elastori_actuate elastorif_actuate
#define elastori_bending_energy elastorif_bending_energy
#define elastori_check_target_closure elastorif_check_target_closure
#define elastori_clear_anchor elastorif_clear_anchor
#define elastori_clear_drag elastorif_clear_drag
#define elastori_clear_drags elastorif_clear_drags
#define elastori_clear_fixed_pin elastorif_clear_fixed_pin
#define elastori_closure elastorif_closure
#define elastori_default_settings elastorif_default_settings
#define elastori_drag_vector elastorif_drag_vector
#define elastori_edge_count elastorif_edge_count
#define elastori_edge_info elastorif_edge_info
#define elastori_equation_count elastorif_equation_count
#define elastori_evaluate elastorif_evaluate
#define elastori_find_edge elastorif_find_edge
#define elastori_fold elastorif_fold
#define elastori_fold_apply elastorif_fold_apply
#define elastori_fold_desc elastorif_fold_desc
#define elastori_fold_free elastorif_fold_free
#define elastori_fold_read elastorif_fold_read
#define elastori_fold_targets elastorif_fold_targets
#define elastori_get_axial_forces elastorif_get_axial_forces
#define elastori_get_fold_angles elastorif_get_fold_angles
#define elastori_get_force_densities elastorif_get_force_densities
#define elastori_get_positions elastorif_get_positions
#define elastori_get_reactions elastorif_get_reactions
#define elastori_get_z elastorif_get_z
#define elastori_hinge_count elastorif_hinge_count
#define elastori_info elastorif_info
#define elastori_is_anchor elastorif_is_anchor
#define elastori_is_support elastorif_is_support
#define elastori_jacobian_dense elastorif_jacobian_dense
#define elastori_jacobian_triplets elastorif_jacobian_triplets
#define elastori_model elastorif_model
#define elastori_model_create elastorif_model_create
#define elastori_model_desc elastorif_model_desc
#define elastori_model_destroy elastorif_model_destroy
#define elastori_model_error elastorif_model_error
#define elastori_model_init elastorif_model_init
#define elastori_model_memory elastorif_model_memory
#define elastori_model_solver elastorif_model_solver
#define elastori_model_size elastorif_model_size
#define elastori_newton_step elastorif_newton_step
#define elastori_project elastorif_project
#define elastori_rank elastorif_rank
#define elastori_residual elastorif_residual
#define elastori_result_string elastorif_result_string
#define elastori_scene_boundary elastorif_scene_boundary
#define elastori_scene_counts elastorif_scene_counts
#define elastori_scene_generate elastorif_scene_generate
#define elastori_scene_params elastorif_scene_params
#define elastori_set_anchor elastorif_set_anchor
#define elastori_set_drag elastorif_set_drag
#define elastori_set_fixed_pin elastorif_set_fixed_pin
#define elastori_set_positions elastorif_set_positions
#define elastori_set_rest_angle elastorif_set_rest_angle
#define elastori_set_stiffness elastorif_set_stiffness
#define elastori_set_support elastorif_set_support
#define elastori_clear_support elastorif_clear_support
#define elastori_set_z elastorif_set_z
#define elastori_settings elastorif_settings
#define elastori_solve_min_norm elastorif_solve_min_norm
#define elastori_stability elastorif_stability
#define elastori_status_string elastorif_status_string
#define elastori_step elastorif_step
#define elastori_triangle_count elastorif_triangle_count
#define elastori_triangles elastorif_triangles
#define elastori_unknown_count elastorif_unknown_count
#define elastori_vertex_count elastorif_vertex_count
#define elastori_fold_write elastorif_fold_write
#define elastori_obj_write elastorif_obj_write
#endif

#if (defined(ELASTORI_NO_STDIO) || defined(ELASTORI_NO_MALLOC)) && !defined(ELASTORI_NO_FOLD)
#define ELASTORI_NO_FOLD /* FOLD text I/O formats and parses numbers with stdio and strtod */
#endif

#include <stddef.h>

#ifdef ELASTORI_STATIC
#if defined(__GNUC__) || defined(__clang__)
#define ELASTORI_API static __attribute__((unused)) /* a host need not call every function */
#else
#define ELASTORI_API static
#endif
#else
#define ELASTORI_API extern
#endif

#ifdef __cplusplus
extern "C" {
#endif

#ifdef ELASTORI_FLOAT
typedef float elastori_real;
#else
typedef double elastori_real;
#endif

typedef enum elastori_result {
    ELASTORI_OK = 0,
    ELASTORI_ERROR_INVALID_ARGUMENT, /* a NULL pointer, an index out of range, a bad setting */
    ELASTORI_ERROR_INVALID_MESH,     /* the mesh cannot be modelled (message says where) */
    ELASTORI_ERROR_NON_FINITE,       /* NaN or Inf in the input */
    ELASTORI_ERROR_OUT_OF_MEMORY,    /* the allocator returned NULL */
    ELASTORI_ERROR_BUFFER_TOO_SMALL, /* the caller's buffer cannot hold the model */
    ELASTORI_ERROR_CAPACITY          /* more anchors than the model was created for */
} elastori_result;

typedef enum elastori_status {
    ELASTORI_STATUS_CONVERGED = 0,  /* every residual below the tolerance */
    ELASTORI_STATUS_MAX_NEWTON,     /* settings.max_newton iterations were not enough; the next
                                       frame goes on from there (from a state far from
                                       equilibrium it corrects before applying any drag) */
    ELASTORI_STATUS_MAX_ITERATIONS, /* matrix-free: a solve's settings.max_iterations Krylov
                                       steps ran out before Newton had a step that pays; the
                                       next frame goes on from there */
    ELASTORI_STATUS_TIME_LIMIT,     /* settings.time_budget ran out; the next frame goes on */
    ELASTORI_STATUS_STALLED,        /* no Newton step lowered the residual (the rounding floor
                                       of a nearly singular C, or solves too inaccurate to go
                                       on), near equilibrium or from a frame that began far
                                       from it: the state is kept. A fold: no continuation step
                                       converged from the percent reached */
    ELASTORI_STATUS_UNDONE,         /* stalled far from equilibrium (a residual above
                                       sqrt(tolerance)) in a frame that began near it: the frame
                                       was undone, the state is the previous frame's */
    ELASTORI_STATUS_INFEASIBLE,     /* the constraints contradict each other (e.g. anchors vs.
                                       lengths), as shown by an accurate least-squares step:
                                       the state is the least-squares nearest one */
    ELASTORI_STATUS_NON_FINITE      /* a non-finite value appeared; the frame was undone */
} elastori_status;

typedef enum elastori_edge_kind {
    ELASTORI_EDGE_DEFAULT = 0, /* as derived from the mesh */
    ELASTORI_EDGE_BOUNDARY,
    ELASTORI_EDGE_CREASE,
    ELASTORI_EDGE_BENDING,
    ELASTORI_EDGE_RIGID
} elastori_edge_kind;

typedef enum elastori_solver {
    ELASTORI_SOLVER_AUTO = 0,  /* the default: DENSE up to 6 vertices, SPARSE above (measured
                                  crossover: 6 vertices 18 / 21 us a frame, 8 vertices 44 / 29 us);
                                  CG under ELASTORI_NO_MALLOC (no heap to size a sparse factor) */
    ELASTORI_SOLVER_DENSE,     /* complete orthogonal decomposition (Householder QR, pivoting):
                                  small models, the reference, rank, null-space and stability */
    ELASTORI_SOLVER_SPARSE,    /* LDL^T of the quasi-definite KKT matrix in a nested-dissection
                                  order, with iterative refinement: every size from 8 vertices */
    ELASTORI_SOLVER_CG         /* matrix-free: Jacobi-preconditioned CG on C C^T for the projection,
                                  LSQR for the Newton steps; no stored factor (small memory, many
                                  iterations) */
} elastori_solver;

typedef struct elastori_error {
    elastori_result code;
    char message[224];
} elastori_error;

typedef struct elastori_allocator {
    void *(*alloc)(size_t bytes, void *user); /* must return 8-byte aligned memory */
    void (*free)(void *ptr, size_t bytes, void *user);
    void *user;
} elastori_allocator;

/* Host parallelism, as Box2D v3's enqueueTask / finishTask: the library splits work into
   independent items and asks the host to run task(begin, end, worker, task_context) over [0,
   item_count), in ranges of at least min_range items, on workers numbered 0 .. worker_count - 1
   (a game's job system or a thread pool: examples/thread_pool.h). enqueue returns a handle that
   finish waits on until every range has run, or NULL after running the whole task itself. */
typedef void elastori_task_fn(int begin, int end, int worker, void *task_context);
typedef void *elastori_enqueue_task_fn(elastori_task_fn *task, int item_count, int min_range, void *task_context, void *user_context);
typedef void elastori_finish_task_fn(void *user_task, void *user_context);

/* Everything needed to build a model. Zero-initialize, then fill what you have: a zero means
   the default. Edges may be named by their two vertices to override what the mesh says. */
typedef struct elastori_model_desc {
    /* the sheet */
    int vertex_count;                  /* required */
    int dim;                           /* required: 2 (z = 0) or 3 */
    const elastori_real *coords;       /* required: dim * vertex_count, the rest state (lengths, heights) */
    int face_count;                    /* required */
    const int *face_sizes;             /* corners per face; NULL: all faces are triangles */
    const int *face_vertices;          /* required: corners of all faces, concatenated, counter-clockwise */
    /* the hinges */
    elastori_edge_kind diagonal_kind;  /* the diagonals triangulation adds: BENDING (default) or RIGID */
    elastori_real crease_stiffness;    /* interior polygon sides; 0: free creases */
    elastori_real bending_stiffness;   /* the added diagonals; 0: 1 */
    int edge_count;                    /* per-edge overrides (0: none), each edge named by its two vertices: */
    const int *edge_vertices;          /*   2 * edge_count vertex indices */
    const elastori_edge_kind *edge_kinds;  /*   NULL: kinds unchanged (a BOUNDARY edge stays boundary) */
    const elastori_real *edge_stiffness;   /*   NULL: the kind's default; each >= 0 */
    const elastori_real *edge_rest_angle;  /*   degrees, FOLD sign; NULL or an entry NaN: the angle in coords
                                              (the start is at rest) */
    /* the solvers */
    int max_anchors;                   /* anchors that may be set at one time; 0: 16 */
    elastori_solver solver;            /* AUTO: dense up to 6 vertices, sparse above; matrix-free without a heap */
    int flat_start;                    /* the scratch of folding off a flat sheet (see elastori_actuate). 0: the
                                          dense second-order start (about (3V + E)^2 + 11 V^2 reals) when the
                                          coords are planar and V <= 128, and with the sparse back-end the
                                          energy's Cholesky (a fraction of the KKT factor) when they are
                                          planar; 1: both always; -1: neither */
    /* host parallelism: the sparse back-end's factorization and triangular solves, over the two
       halves of its nested dissection (results within rounding of one worker's: tested) */
    int worker_count;                  /* 0 or 1: everything on the calling thread; >= 2: both callbacks */
    elastori_enqueue_task_fn *enqueue_task;
    elastori_finish_task_fn *finish_task;
    void *user_task_context;           /* handed to both callbacks */
} elastori_model_desc;

/* Per-frame settings. Zero-initialize (or pass NULL) for the defaults, given as double / float. */
typedef struct elastori_settings {
    /* accuracy */
    elastori_real tolerance;           /* 1e-12 / 2e-5: relative residual of a converged state: equilibrium over
                                          kref / lbar, lengths and anchors over lbar, rigid angles in radians;
                                          the equilibrium one may instead reach the rounding floor of its forces
                                          (16 eps times their largest sum of magnitudes at a vertex), where
                                          slivers put that above the tolerance */
    elastori_real linear_tolerance;    /* 1e-12 / 1e-5: sparse and matrix-free back-ends: relative accuracy of
                                          the projection's solve and the floor for the Newton steps' (each is
                                          solved to a tenth of tolerance over the residual, at most 1e-2).
                                          Looser is faster; the state then moves along the manifold by about
                                          linear_tolerance x the step a frame (no longer the dense path) */
    elastori_real rank_tolerance;      /* 1e-10 / 1e-5: |R_kk| <= rank_tolerance |R_00| ends the dense rank; the
                                          sparse one counts singular values (rows scaled to unit norm) above
                                          max(rank_tolerance, 2 sqrt(eps)) sigma_max */
    /* budgets: a frame that spends one ends with its status, and the next frame goes on */
    int max_newton;                    /* 20: Newton iterations a sub-step (MAX_NEWTON) */
    int max_iterations;                /* 20000: matrix-free back-end: Krylov iterations a solve (MAX_ITERATIONS) */
    double (*clock)(void *clock_user); /* NULL: a host clock returning seconds (any origin, non-decreasing) */
    void *clock_user;
    elastori_real time_budget;         /* 0 (none): seconds an elastori_step call may take with clock, checked
                                          before every Newton iteration and every 64 Krylov iterations
                                          (TIME_LIMIT; the state is kept) */
    /* the drag */
    int sub_steps;                     /* 1: a frame's drag is split into this many projected steps */
    elastori_real max_step;            /* 0.1: largest drag displacement a frame, in mean edge lengths */
    elastori_real force_density_scale; /* 1: the projection's metric (see UNITS above) */
    int plain_projection;              /* 0: the step is t d, d = (I - C+ C) d0 the projected drag (eq. 17) and
                                          t >= 1 the length that best moves the dragged vertices to their
                                          targets (|d|^2 / |d restricted to them|^2, at most 100, no vertex
                                          moving more than max_step); 1: t = 1, the literal eq. 17 step (one
                                          dragged vertex then moves about 1/V of the drag a frame) */
    /* what a frame reports */
    int stability;                     /* 0; 1: each converged frame also counts info.negative_curvature (as
                                          elastori_stability; elastori_actuate counts it after every
                                          continuation step whatever this says) */
} elastori_settings;

typedef struct elastori_info {
    elastori_status status;
    int newton_iterations;           /* summed over sub-steps */
    int factorizations;
    int refinements;                 /* sparse back-end: refinement steps; CG back-end: Krylov
                                        iterations, summed over the frame's solves */
    int rank;                        /* of C at the last factorization (0 if none) */
    int nullity;                     /* unknowns - rank */
    elastori_real equilibrium_residual; /* max_u |F_u| / (kref / lbar), non-support u */
    elastori_real length_residual;      /* max_e |l_e - l0_e| / lbar */
    elastori_real anchor_residual;      /* max |x_u - p_u| / lbar */
    elastori_real rigid_residual;       /* max |rho - rho0| over rigid hinges, radians */
    elastori_real drag_applied;         /* norm of the drag d0 (mean edge lengths) */
    elastori_real drag_projected;       /* norm of the projected step t d taken (same units) */
    int negative_curvature;             /* directions in which the energy curves down on the constraint
                                           set at the final state (supports held): 0 a stable equilibrium;
                                           -1 unknown (not asked for, or the back-end cannot tell) */
} elastori_info;

typedef struct elastori_model elastori_model;

/* ======================================================================================== */
/* 1. Everyday calls: a model, its boundary conditions, the frame, the results               */
/* ======================================================================================== */

/* Lifetime: create with an allocator (NULL: malloc), or size + init into your buffer. Nothing
   is allocated after creation. */
ELASTORI_API elastori_result   elastori_model_create(const elastori_model_desc *desc, const elastori_allocator *alloc, elastori_model **out,
                                                     elastori_error *err);
ELASTORI_API void              elastori_model_destroy(elastori_model *m); /* only for elastori_model_create */
ELASTORI_API elastori_result   elastori_model_size(const elastori_model_desc *desc, size_t *bytes, elastori_error *err);
ELASTORI_API elastori_result   elastori_model_init(const elastori_model_desc *desc, void *buffer, size_t bytes, elastori_model **out,
                                                   elastori_error *err);
ELASTORI_API size_t            elastori_model_memory(const elastori_model *m);
ELASTORI_API elastori_solver   elastori_model_solver(const elastori_model *m); /* as chosen (AUTO resolved) */
ELASTORI_API const char       *elastori_model_error(const elastori_model *m); /* the last error's message */
ELASTORI_API const char       *elastori_result_string(elastori_result r);
ELASTORI_API const char       *elastori_status_string(elastori_status s);

/* Boundary conditions and parameters, changeable between frames. A support is a vertex whose
   equilibrium is not imposed: its reaction is reported, and its position is an unknown like any
   other (inverse support design). An anchor holds a vertex at p. A fixed pin is both (at the
   vertex's current position): each support adds three freedoms, each anchor takes three away.
   set_support(m, v, 0) is clear_support(m, v). */
ELASTORI_API elastori_result   elastori_set_support(elastori_model *m, int v, int on);
ELASTORI_API elastori_result   elastori_clear_support(elastori_model *m, int v);
ELASTORI_API elastori_result   elastori_set_anchor(elastori_model *m, int v, const elastori_real p[3]);
ELASTORI_API elastori_result   elastori_clear_anchor(elastori_model *m, int v);
ELASTORI_API elastori_result   elastori_set_fixed_pin(elastori_model *m, int v);
ELASTORI_API elastori_result   elastori_clear_fixed_pin(elastori_model *m, int v);
ELASTORI_API elastori_result   elastori_set_drag(elastori_model *m, int v, const elastori_real target[3]);
ELASTORI_API elastori_result   elastori_clear_drag(elastori_model *m, int v);
ELASTORI_API void              elastori_clear_drags(elastori_model *m);
ELASTORI_API int               elastori_is_support(const elastori_model *m, int v);
ELASTORI_API int               elastori_is_anchor(const elastori_model *m, int v);
ELASTORI_API elastori_result   elastori_set_stiffness(elastori_model *m, int e, elastori_real k);
ELASTORI_API elastori_result   elastori_set_rest_angle(elastori_model *m, int e, elastori_real deg);

/* The per-frame call. For each sub-step, the drags (clamped to max_step) are projected onto the
   tangent space (eq. 17), the state moves by the projected step, and minimum-norm Newton-Raphson
   corrects it to equilibrium. A sub-step that starts far from equilibrium (residual above
   sqrt(tolerance)) only corrects. A NON_FINITE frame is undone entirely. A model that keeps the
   scratch of folding off the flat sheet (desc flat_start) retries a correction that did not
   converge with its equilibrated dense Newton (not under a time budget). */
ELASTORI_API elastori_result   elastori_step(elastori_model *m, const elastori_settings *s, elastori_info *info);
ELASTORI_API elastori_settings elastori_default_settings(void);

/* Results, in the caller's units (E: elastori_edge_count, V: elastori_vertex_count). */
ELASTORI_API void              elastori_get_positions(const elastori_model *m, elastori_real *xyz); /* 3 V */
ELASTORI_API void              elastori_get_reactions(const elastori_model *m, elastori_real *r); /* 3 V, 0 off supports */
ELASTORI_API void              elastori_get_fold_angles(const elastori_model *m, elastori_real *deg); /* E, 0 on the boundary */
ELASTORI_API void              elastori_get_force_densities(const elastori_model *m, elastori_real *w); /* E */
ELASTORI_API void              elastori_get_axial_forces(const elastori_model *m, elastori_real *f); /* E, w l */
ELASTORI_API elastori_real     elastori_bending_energy(const elastori_model *m);
ELASTORI_API elastori_result   elastori_set_positions(elastori_model *m, const elastori_real *xyz);

/* ======================================================================================== */
/* 2. Folding to target angles                                                               */
/* ======================================================================================== */

/* Drives the rest angle of every edge e with has_target[e] from from_percent to to_percent of
   target_deg[e] (degrees, FOLD sign), in continuation steps of at most max_step_percent (0: 5),
   correcting to equilibrium after each step with up to 20 calls of elastori_step (drags are
   ignored: clear them first). A step that does not converge is undone and halved, down to 1/64
   of the largest step; there the pattern cannot go on (a lock, a bifurcation or an infeasible
   target) and the call stops. *reached_percent is the last percent at which the state was in
   equilibrium; info is that of the last step tried (its status says why it stopped). Only
   hinges with a positive stiffness are driven.
   Targets that close (every hinge can sit at its rest angle at once, as the angles of a
   folded state do: elastori_check_target_closure) have a state of zero energy, the end of
   every path that reaches them; it is built directly, in sweeps over the hinges (from the
   triangle nearest the centroid, which keeps its place), when it is an equilibrium to the
   tolerance: info.newton_iterations 0. */
ELASTORI_API elastori_result   elastori_actuate(elastori_model *m, const elastori_real *target_deg, const unsigned char *has_target,
                                                elastori_real from_percent, elastori_real to_percent, elastori_real max_step_percent,
                                                const elastori_settings *s, elastori_real *reached_percent, elastori_info *info);

/* Rigid loop closure of target angles: can the panels stay flat with every edge at its target?
   Around an interior vertex, the rotations by its sector angles (from the rest lengths) and by
   its edges' fold angles (target_deg x percent / 100 where has_target; 0, a flat panel, for
   bending edges without one) must compose to the identity. A vertex where they do not has no
   rigid state with those angles: actuation can only reach an elastic compromise there (panels
   bend). has_target NULL: every edge has one. Vertices with a crease that has no target, or on
   the boundary, are not checked.
   tolerance: the largest |product - I| (Frobenius, about the angle error in radians) counted
   as closed (0: 1e-3, 0.06 degrees: files that round their coordinates leave 1e-5 here). */
typedef struct elastori_closure {
    int checked;                /* interior vertices whose edges all have an angle */
    int open;                   /* of those, the ones whose loop does not close */
    int worst_vertex;           /* -1 if none was checked */
    elastori_real worst_error;  /* |product - I| there */
} elastori_closure;
ELASTORI_API elastori_result   elastori_check_target_closure(const elastori_model *m, const elastori_real *target_deg,
                                                             const unsigned char *has_target, elastori_real percent,
                                                             elastori_real tolerance, elastori_closure *out);

/* ======================================================================================== */
/* 3. Queries: sizes, topology, residuals, rank, stability                                   */
/* ======================================================================================== */

ELASTORI_API int               elastori_vertex_count(const elastori_model *m);
ELASTORI_API int               elastori_edge_count(const elastori_model *m);
ELASTORI_API int               elastori_triangle_count(const elastori_model *m);
ELASTORI_API int               elastori_hinge_count(const elastori_model *m); /* interior edges */
ELASTORI_API int               elastori_active_hinge_count(const elastori_model *m); /* k > 0 or rigid */
ELASTORI_API int               elastori_unknown_count(const elastori_model *m);
ELASTORI_API int               elastori_equation_count(const elastori_model *m); /* with the current supports and anchors */
ELASTORI_API elastori_result   elastori_edge_info(const elastori_model *m, int e, int *u, int *v, elastori_edge_kind *kind,
                                                  elastori_real *stiffness, elastori_real *rest_angle_deg);
ELASTORI_API int               elastori_find_edge(const elastori_model *m, int u, int v); /* -1 if none */
ELASTORI_API const int        *elastori_triangles(const elastori_model *m); /* 3 a triangle, counter-clockwise */
/* Residuals of the current state (fills the residual fields of info; status CONVERGED if all
   are below settings->tolerance, MAX_NEWTON otherwise: no iteration is made). */
ELASTORI_API elastori_result   elastori_evaluate(elastori_model *m, const elastori_settings *s, elastori_info *info);
/* Rank and nullity of C at the current state (one factorization). Dense: the complete
   orthogonal decomposition, |R_kk| <= rank_tolerance |R_00| ends the rank. Sparse: the singular
   values of C with its rows scaled to unit norm above max(rank_tolerance, 2 sqrt(eps)) sigma_max,
   counted by the inertia of an LDL^T (about 3e-8 sigma_max in double; the kept factor is rebuilt
   at the next frame). The matrix-free back-end returns ELASTORI_ERROR_INVALID_ARGUMENT. */
ELASTORI_API elastori_result   elastori_rank(elastori_model *m, const elastori_settings *s, int *rank, int *nullity);
/* Directions of negative curvature of the energy on the constraint set at the current state
   (supports held where they are): 0 for a stable equilibrium, -1 at a flat or flat-folded
   state (every hinge at 0 or 180 degrees: there the lengths hold the out-of-plane motion at
   second order only, and this first-order count cannot decide). Dense back-end: one symmetric
   factorization of 3 V rows. Sparse: one factorization of the energy's block matrix on the
   vertex graph, where it is reserved (a flat sheet at creation, desc flat_start; every support
   anchored), else -1. The matrix-free back-end returns ELASTORI_ERROR_INVALID_ARGUMENT: build a
   dense model of the same mesh, elastori_set_z it and set its rest angles. */
ELASTORI_API elastori_result   elastori_stability(elastori_model *m, const elastori_settings *s, int *negative);

/* ======================================================================================== */
/* 4. FOLD files and OBJ (define ELASTORI_NO_FOLD to leave them out)                         */
/* ======================================================================================== */

/* elastori_fold_read parses a FOLD text (frame 0 = the top level, k >= 1 = file_frames[k-1],
   inheriting from the top level when frame_inherit is true) with the allocator (NULL: malloc).
   It keeps vertices_coords (2D or 3D), edges_vertices, edges_assignment, edges_foldAngle (or
   edges_foldAngles; null = no target), faces_vertices (rebuilt from the planar edge graph when
   missing: faces_rebuilt = 1) and elastori's namespaced fields. Assignments map to kinds:
   M, V, U: crease; F, J: bending (a join lies inside one flat face); B: as the mesh says; C: a
   cut, refused by the model when it lies inside the sheet. Every error names the field, the
   index and the line; on error nothing is handed back. */
typedef struct elastori_fold {
    int vertex_count, edge_count, face_count, index_count, frame_count, faces_rebuilt;
    elastori_real *coords;                                 /* 3 per vertex */
    int *edge_vertices;                                    /* 2 per edge */
    char *edge_assignment;                                 /* 'B','M','V','F','U','C','J' */
    elastori_edge_kind *edge_kind;
    elastori_real *edge_fold_angle; unsigned char *edge_has_angle;    /* target, degrees */
    elastori_real *edge_stiffness; unsigned char *edge_has_stiffness;
    elastori_real *edge_rest_angle; unsigned char *edge_has_rest;     /* degrees */
    int *face_sizes, *face_vertices;
    unsigned char *vertex_support;
    elastori_real *vertex_anchor; unsigned char *vertex_has_anchor;
    char unit[32];                                         /* frame_unit, "" if absent */
    void *block; size_t block_bytes; elastori_allocator alloc; /* storage */
} elastori_fold;
typedef int (*elastori_write_fn)(void *user, const char *bytes, size_t len); /* 0: written */
#ifndef ELASTORI_NO_FOLD
ELASTORI_API elastori_result   elastori_fold_read(const char *text, size_t len, int frame, const elastori_allocator *alloc,
                                                  elastori_fold *fold, elastori_error *err);
ELASTORI_API void              elastori_fold_free(elastori_fold *fold);
/* Points desc at the fold's arrays, keeping desc->solver, max_anchors, flat_start and the
   host parallelism as the caller set them (zero-initialize desc first). Edges without edges_elastori:stiffness get
   crease_stiffness (creases) or bending_stiffness (F, J and the added diagonals). */
ELASTORI_API elastori_result   elastori_fold_desc(elastori_fold *fold, elastori_real crease_stiffness, elastori_real bending_stiffness,
                                                  elastori_model_desc *desc);
/* Sets the supports and anchors the file names. */
ELASTORI_API elastori_result   elastori_fold_apply(elastori_model *m, const elastori_fold *fold);
/* The file's target angles (edges_foldAngle) in the model's edge numbering, for
   elastori_actuate: target_deg and has_target have elastori_edge_count(m) entries. */
ELASTORI_API elastori_result   elastori_fold_targets(const elastori_model *m, const elastori_fold *fold, elastori_real *target_deg,
                                                     unsigned char *has_target);
/* Writes the current state as a FOLD 1.2 file (frame_classes ["foldedForm"], 3D coordinates in
   the caller's units): vertices_coords, edges_vertices, edges_assignment (B boundary, M/V by the
   sign of the fold angle on creases, U for an unfolded crease, F bending and rigid edges),
   edges_foldAngle (degrees, valley positive), faces_vertices (the triangles, counter-clockwise),
   and elastori's own fields: vertices_elastori:support (booleans), vertices_elastori:anchor
   ([x,y,z] or null), vertices_elastori:reaction ([x,y,z] or null), edges_elastori:forceDensity,
   edges_elastori:axialForce, edges_elastori:stiffness, edges_elastori:restAngle (degrees),
   edges_elastori:kind. A non-zero return of write stops the writer with
   ELASTORI_ERROR_INVALID_ARGUMENT. */
ELASTORI_API elastori_result   elastori_fold_write(elastori_model *m, elastori_write_fn write, void *user, const char *creator);
/* Wavefront OBJ of the current state: v lines (caller's units), f lines (the triangles,
   counter-clockwise, 1-based), and an l line per crease so that viewers can draw them. */
ELASTORI_API elastori_result   elastori_obj_write(const elastori_model *m, elastori_write_fn write, void *user);
/* the 0.5.0 names of the writers (fold_write pairs with fold_read) */
#define elastori_write_fold elastori_fold_write
#define elastori_write_obj elastori_obj_write
#endif

/* ======================================================================================== */
/* 5. Scene generators                                                                       */
/* ======================================================================================== */

/* Vertex numbering:
   MIURA m x n (a, b, sector_deg, tilt_deg; defaults 1, 1, 60, 30; flat = 1 for tilt 0): vertex (i, j), i = 0..m,
     j = 0..n, has index j (m + 1) + i and lies at (i S, j L + V [i odd], H [j odd]) (docs/DESIGN.md section 9).
     Quads (i,j),(i+1,j),(i+1,j+1),(i,j+1), diagonal (i,j)-(i+1,j+1).
   EGGBOX m x n (pitch 1, height 0.4): vertex (i, j) at (i p, j p, h ((i mod 2) + (j mod 2))),
     numbered and split as MIURA.
   QUAD_GRID m x n (pitch 1): a flat grid numbered as MIURA whose interior sides are bending
     edges too (crease_stiffness = bending stiffness), for the kinematic surface of Fig. 7.
   FAN m rulings, n rings (radius 1, span_deg 180): vertex 0 is the centre (the point crease),
     ring r = 1..n, ruling k = 0..m has index 1 + (r - 1)(m + 1) + k, at radius r R / n, angle
     k span / m. Triangles at the centre, quads between rings; every interior edge bends.
   RIBBON m segments (length 10, width 1, skew_deg 0): vertex (i, j), j = 0, 1, index j (m+1) + i,
     at (i length / m + j width tan(skew), j width, 0); rulings (i,0)-(i,1) and the diagonals bend. */
typedef enum elastori_scene_kind {
    ELASTORI_SCENE_MIURA = 1,
    ELASTORI_SCENE_EGGBOX,
    ELASTORI_SCENE_QUAD_GRID,
    ELASTORI_SCENE_FAN,
    ELASTORI_SCENE_RIBBON
} elastori_scene_kind;

typedef struct elastori_scene_params {
    elastori_scene_kind kind;
    int m, n;
    elastori_real a, b, sector_deg, tilt_deg; /* Miura */
    elastori_real pitch, height;             /* eggbox, quad grid */
    elastori_real radius, span_deg;          /* fan */
    elastori_real length, width, skew_deg;   /* ribbon */
    int flat;                                /* Miura: tilt 0; eggbox: height 0 (bifurcation) */
} elastori_scene_params;

ELASTORI_API elastori_result   elastori_scene_counts(const elastori_scene_params *p, int *vertex_count, int *face_count, int *index_count,
                                                     elastori_error *err);
/* Fills coords (3 * vertex_count), face_sizes (face_count), face_vertices (index_count) and
   points desc at them (the rest of desc is reset to the scene's defaults). */
ELASTORI_API elastori_result   elastori_scene_generate(const elastori_scene_params *p, elastori_real *coords, int *face_sizes,
                                                       int *face_vertices, elastori_model_desc *desc, elastori_error *err);
/* The boundary cycle of a grid scene (MIURA, EGGBOX, QUAD_GRID: 2 (m + n) vertices,
   counter-clockwise from vertex 0), for choosing supports along it. Writes at most cap
   vertices; returns the cycle's length, or -1 for scenes that are not grids. */
ELASTORI_API int               elastori_scene_boundary(const elastori_scene_params *p, int *out, int cap);

/* ======================================================================================== */
/* 6. Internal units (tests, exporters, other solvers)                                       */
/* ======================================================================================== */

/* z has elastori_unknown_count() entries: x / lbar from the rest centroid (3 V), force densities
   s w lbar^2 / kref (E), rigid moments s mu / kref; r has elastori_equation_count() rows in the
   order: equilibrium of each non-support vertex (3, ascending), lengths (E: (l^2 - l0^2) / (2 l0),
   internal units), anchors (3 each, by vertex), rigid hinges. C is stored column-major
   (ld = rows); elastori_jacobian_dense needs the dense back-end, elastori_jacobian_triplets
   works with every back-end. */
ELASTORI_API void              elastori_get_z(const elastori_model *m, elastori_real *z);
ELASTORI_API elastori_result   elastori_set_z(elastori_model *m, const elastori_real *z);
ELASTORI_API elastori_result   elastori_residual(elastori_model *m, const elastori_real *z, elastori_real *r);
ELASTORI_API elastori_result   elastori_jacobian_dense(elastori_model *m, const elastori_real *z, elastori_real *C);
/* The non-zeros of C at state z (NULL: the current one), any back-end: rows in the order of
   elastori_residual, columns in the order of z. Writes at most cap entries and returns how
   many there are (call with cap 0 to count); 0 for a NULL model, -1 for a negative cap or NULL
   arrays with cap > 0. */
ELASTORI_API int               elastori_jacobian_triplets(elastori_model *m, const elastori_real *z, int *rows, int *cols,
                                                          elastori_real *vals, int cap);
/* The drag vector d0 the next frame would project (clamped to max_step); d = (I - C+ C) d0;
   x = C+ b, the minimum-norm least-squares solution of C x = b; dz = -C+ r, the minimum-norm
   Newton step; each at the current state. */
ELASTORI_API elastori_result   elastori_drag_vector(elastori_model *m, const elastori_settings *s, elastori_real *d0);
ELASTORI_API elastori_result   elastori_project(elastori_model *m, const elastori_settings *s, const elastori_real *d0, elastori_real *d);
ELASTORI_API elastori_result   elastori_solve_min_norm(elastori_model *m, const elastori_settings *s, const elastori_real *b,
                                                       elastori_real *x);
ELASTORI_API elastori_result   elastori_newton_step(elastori_model *m, const elastori_settings *s, elastori_real *dz);

#ifdef __cplusplus
}
#endif
#endif /* ELASTORI_H */

/* ======================================================================================== */
#ifdef ELASTORI_IMPLEMENTATION
#ifndef ELASTORI_IMPLEMENTATION_DONE
#define ELASTORI_IMPLEMENTATION_DONE

#include <math.h>
#include <string.h>
#include <stdarg.h>
#include <stdint.h>
#ifndef ELASTORI_NO_STDIO
#include <stdio.h>  /* vsnprintf only: messages are formatted into caller-visible buffers */
#endif
#ifndef ELASTORI_NO_MALLOC
#include <stdlib.h> /* malloc/free for the default allocator; strtod for the FOLD reader */
#endif

#ifndef ELASTORI__TRACE
#define ELASTORI__TRACE(args) /* development: define as printf args to follow the solvers */
#endif

#ifndef ELASTORI_NO_FOLD
#include <locale.h> /* the reader maps JSON's '.' to the locale's decimal point for strtod */
#endif

#ifdef ELASTORI_FLOAT
#define ELASTORI__EPS 1.1920929e-07f
#ifndef ELASTORI_SQRT
#define ELASTORI_SQRT(x) sqrtf(x)
#endif
#ifndef ELASTORI_FABS
#define ELASTORI_FABS(x) fabsf(x)
#endif
#ifndef ELASTORI_ATAN2
#define ELASTORI_ATAN2(y, x) atan2f(y, x)
#endif
#ifndef ELASTORI_SIN
#define ELASTORI_SIN(x) sinf(x)
#endif
#ifndef ELASTORI_COS
#define ELASTORI_COS(x) cosf(x)
#endif
#ifndef ELASTORI_TAN
#define ELASTORI_TAN(x) tanf(x)
#endif
#ifndef ELASTORI_LOG
#define ELASTORI_LOG(x) logf(x)
#endif
#else
#define ELASTORI__EPS 2.220446049250313e-16
#ifndef ELASTORI_SQRT
#define ELASTORI_SQRT(x) sqrt(x)
#endif
#ifndef ELASTORI_FABS
#define ELASTORI_FABS(x) fabs(x)
#endif
#ifndef ELASTORI_ATAN2
#define ELASTORI_ATAN2(y, x) atan2(y, x)
#endif
#ifndef ELASTORI_SIN
#define ELASTORI_SIN(x) sin(x)
#endif
#ifndef ELASTORI_COS
#define ELASTORI_COS(x) cos(x)
#endif
#ifndef ELASTORI_TAN
#define ELASTORI_TAN(x) tan(x)
#endif
#ifndef ELASTORI_LOG
#define ELASTORI_LOG(x) log(x)
#endif
#endif

#ifndef ELASTORI_ASSERT
#define ELASTORI_ASSERT(x) ((void)0)
#endif

#ifdef ELASTORI_USE_BLAS
#include <cblas.h>
#endif

#ifdef ELASTORI_STATIC
#define ELASTORI_DEF ELASTORI_API
#else
#define ELASTORI_DEF
#endif

typedef elastori_real elastori__r;
#define ELASTORI__PI ((elastori__r)3.14159265358979323846)
#define ELASTORI__DEG ((elastori__r)(180.0 / 3.14159265358979323846))
#if defined(__cplusplus)
#define ELASTORI__RESTRICT __restrict
#else
#define ELASTORI__RESTRICT restrict
#endif
#define ELASTORI__QR_NB 32 /* panel width of the dense back-end's blocked QR */
#define ELASTORI__QR_BLOCK_MIN (2 * ELASTORI__QR_NB) /* fewer rows: the pivoted QR alone */
#define ELASTORI__QR_BLOCK_SKIP 8 /* factorizations left to the pivoted QR after it had to decide */
#define ELASTORI__SN_CHUNK 16 /* target columns of one tiled supernodal update */
/* The dense QR's and the sparse LDL^T's level-3 updates run in 8 x 4 register tiles on x86
   with AVX (measured: 2.3x the four-axpy pass with AVX-512). With x86-64's baseline SSE2 (two
   lanes, no fused multiply-add) the tile is 4-12% slower than the four-axpy pass, which there
   already runs at the adder's throughput; other targets (ARM, wasm) keep the four-axpy pass
   until the tile is measured on them. */
#if !defined(ELASTORI_USE_BLAS) && !defined(ELASTORI__NO_TILE) && defined(__AVX__)
#define ELASTORI__TILE 1
#endif

/* ---------------------------------------------------------------------------------------- */
/* Small helpers: errors, finiteness, 3-vectors                                              */
/* ---------------------------------------------------------------------------------------- */

#ifdef ELASTORI_NO_STDIO
/* Freestanding hosts: a formatter for the messages' own conversions (%d %ld %lu %s %c; numbers
   with a precision or %g print as integers). */
static void elastori__vformat(char *out, size_t cap, const char *fmt, va_list ap) {
    size_t k = 0;
    if (!cap) return;
    for (; *fmt && k + 1 < cap; ++fmt) {
        char num[32];
        const char *s = num;
        int n = 0, neg = 0, is_long = 0;
        unsigned long u = 0;
        if (*fmt != '%') { out[k++] = *fmt; continue; }
        ++fmt;
        while (*fmt == '.' || (*fmt >= '0' && *fmt <= '9')) ++fmt;
        if (*fmt == 'l') { is_long = 1; ++fmt; }
        switch (*fmt) {
        case 'd': {
            long v = is_long ? va_arg(ap, long) : va_arg(ap, int);
            neg = v < 0;
            u = neg ? 0ul - (unsigned long)v : (unsigned long)v;
            break;
        }
        case 'u': u = is_long ? va_arg(ap, unsigned long) : va_arg(ap, unsigned); break;
        case 'f': case 'g': case 'e': { double v = va_arg(ap, double); neg = v < 0; u = (unsigned long)(neg ? -v : v); break; }
        case 'c': num[0] = (char)va_arg(ap, int); num[1] = 0; goto copy;
        case 's': s = va_arg(ap, const char *); if (!s) s = "(null)"; goto copy;
        case '%': num[0] = '%'; num[1] = 0; goto copy;
        default: num[0] = '?'; num[1] = 0; goto copy;
        }
        n = 31; num[n] = 0;
        do { num[--n] = (char)('0' + u % 10); u /= 10; } while (u && n > 1);
        if (neg) num[--n] = '-';
        s = num + n;
    copy:
        while (*s && k + 1 < cap) out[k++] = *s++;
        if (!*fmt) break;
    }
    out[k] = 0;
}
#define ELASTORI__VFORMAT elastori__vformat
#else
#define ELASTORI__VFORMAT vsnprintf
#endif

static elastori_result elastori__fail(elastori_error *err, elastori_result code, const char *fmt, ...) {
    if (err) {
        va_list ap;
        va_start(ap, fmt);
        err->code = code;
        ELASTORI__VFORMAT(err->message, sizeof err->message, fmt, ap);
        va_end(ap);
    }
    return code;
}

static int elastori__finite(elastori__r x) { return x == x && x - x == 0; }

static void elastori__sub(elastori__r *o, const elastori__r *a, const elastori__r *b) {
    o[0] = a[0] - b[0]; o[1] = a[1] - b[1]; o[2] = a[2] - b[2];
}
static elastori__r elastori__dot(const elastori__r *a, const elastori__r *b) {
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
static void elastori__cross(elastori__r *o, const elastori__r *a, const elastori__r *b) {
    elastori__r t0 = a[1] * b[2] - a[2] * b[1], t1 = a[2] * b[0] - a[0] * b[2], t2 = a[0] * b[1] - a[1] * b[0];
    o[0] = t0; o[1] = t1; o[2] = t2;
}
static elastori__r elastori__norm3(const elastori__r *a) { return ELASTORI_SQRT(elastori__dot(a, a)); }

static elastori__r elastori__vnorm(const elastori__r *v, int n) {
    /* scaled to avoid overflow for the huge values a diverging iterate can reach */
    elastori__r scale = 0, ssq = 1;
    int i;
    for (i = 0; i < n; ++i) {
        elastori__r a = ELASTORI_FABS(v[i]);
        if (a == 0) continue;
        if (a > scale) { ssq = 1 + ssq * (scale / a) * (scale / a); scale = a; }
        else ssq += (a / scale) * (a / scale);
    }
    return scale * ELASTORI_SQRT(ssq);
}

static int elastori__all_finite(const elastori__r *v, int n) {
    int i;
    for (i = 0; i < n; ++i) if (!elastori__finite(v[i])) return 0;
    return 1;
}

/* ---------------------------------------------------------------------------------------- */
/* Memory: a bump arena over one block, with overflow-checked sizes. The model's arrays grow
   from the bottom; a build step's scratch is taken from the top and given back when the step
   ends. The solvers' workspace is laid out last, after every scratch is given back, so the
   scratch costs nothing beyond the model's own size.                                        */
/* ---------------------------------------------------------------------------------------- */

typedef struct elastori__arena {
    unsigned char *base; /* NULL: only count */
    size_t size, used, peak;
    size_t top;          /* scratch bytes taken from the top (a multiple of 8) */
    int overflow;
} elastori__arena;

static size_t elastori__align8(size_t x) { return (x + 7u) & ~(size_t)7u; }

static void elastori__note_peak(elastori__arena *a) {
    size_t now = elastori__align8(a->used) + a->top;
    if (now > a->peak) a->peak = now;
}

static void *elastori__take(elastori__arena *a, size_t count, size_t elem) {
    size_t start = elastori__align8(a->used), bytes;
    void *p;
    if (start < a->used || (elem && count > ((size_t)-1 - start - a->top - 8u) / elem)) { a->overflow = 1; return NULL; }
    bytes = count * elem;
    if (a->base && start + bytes + a->top > (a->size & ~(size_t)7u)) { a->overflow = 1; return NULL; }
    p = a->base ? (void *)(a->base + start) : NULL;
    a->used = start + bytes;
    elastori__note_peak(a);
    return p;
}

/* Scratch from the top: valid until a->top is set back to what it was before. */
static void *elastori__take_scratch(elastori__arena *a, size_t count, size_t elem) {
    size_t bytes, top;
    if (elem && count > ((size_t)-1 - a->top - elastori__align8(a->used) - 8u) / elem) { a->overflow = 1; return NULL; }
    bytes = elastori__align8(count * elem);
    top = a->top + bytes;
    if (a->base && elastori__align8(a->used) + top > (a->size & ~(size_t)7u)) { a->overflow = 1; return NULL; }
    a->top = top;
    elastori__note_peak(a);
    return a->base ? (void *)(a->base + ((a->size & ~(size_t)7u) - top)) : NULL;
}

/* ---------------------------------------------------------------------------------------- */
/* The model                                                                                 */
/* ---------------------------------------------------------------------------------------- */

typedef struct elastori__hinge {
    int edge;
    int v[4];        /* edge start a, edge end b, wing c of triangle (a,b,c), wing d of (b,a,d) */
    elastori__r c;   /* l / hbar at rest: moment = -k c (rho - rho0) */
} elastori__hinge;

/* The dense back-end's storage: C^T and its column-pivoted QR (see "Dense back-end"). */
typedef struct elastori__qr {
    elastori__r *CT;         /* n x m_max, C transposed, column-major; factored in place */
    elastori__r *tau, *norm, *norm0, *work, *blk; /* reflectors; column norms (now, at the start); BLAS v, w; blocked T, W */
    int *perm;               /* m_max: the rows in pivot order */
    int rank, m, cod, blk_skip;
} elastori__qr;

/* The sparse back-end's storage: the symbolic analysis of K = [H C^T; C -eps I] (order,
   pattern, supernodes), laid out once at creation, and its numeric factor with the policy that
   keeps it across steps (see "Sparse back-end"). */
/* The scratch of the factorization and the solves that a worker owns: one per subtree run in
   parallel (work[0] is the serial one's, the sparse struct's own arrays). */
typedef struct elastori__sp_work {
    int *relpos, *relrow, *head;      /* N, most + 1, nsn: as the sparse struct's */
    elastori__r *gather, *t;          /* the supernode's gathered rows; the forward solve's top rows (work[1]) */
} elastori__sp_work;

typedef struct elastori__sparse {
    int valid, fresh, refresh;        /* kept factor: exists / is of the current blocks / refresh next */
    elastori__r waste;                /* refinement steps beyond a fresh factor's since the last refresh */
    elastori__r fresh_rate;           /* log of a fresh factor's contraction per step (last fresh solve) */
    elastori__r refresh_cost;         /* a factorization's cost in refinement steps (estimated) */
    elastori__r last_ratio;
    elastori__r floor, floor_eps;     /* the last fresh solve that stalled: its last relative update and its eps (0: none yet) */
    elastori__r eps;                  /* regularization of the kept factor (0: the default) */
    int slow;                         /* a fresh solve was slow at the default eps: the top rung is 100 times lower */
    const elastori__r *scale;         /* NULL, or the equilibrated Newton's column (n) and row scales: C is diag(rows)
                                         C diag(cols) in the factor and the products (elastori__sparse_equilibrated_step) */
    int N, nnzL;                      /* nnzL: entries of L below the diagonal */
    int *perm, *pinv, *Kp, *Ki, *map, *parent, *Lnz;
    /* supernodes: columns sn[s] .. sn[s+1]-1 (w of them) share the rows below them,
       rows[snr[s] .. snr[s+1]) (ns, ascending); their block of L is dense, column-major,
       w + ns rows (the w columns' own rows, then those), at Lx + snx[s] */
    int nsn, *sn, *snr, *rows, *sn_of;
    size_t *snx;
    int *relpos, *head, *next, *pos;  /* factorization: row -> block row; descendants to apply */
    int *relrow;                      /* factorization: a descendant's rows -> block rows */
    elastori__r *Kx, *Lx, *D, *y, *b, *s, *t, *rhs, *full;
    elastori__r *gather;              /* the solves' copy of a supernode's t (its own rows, then S); the factor's update columns */
    elastori__r *save, *g;            /* n each: the eps ladder's fallback step and its normal residual */
    /* two workers: the supernodes s < top with bin[s] = i are whole subtrees of the supernodal
       elimination tree, independent of the other bin's; top .. nsn - 1 (columns from top_col on)
       are the rest, every other supernode's ancestors */
    int split, top, top_col;
    int positive;                     /* pivots must be positive (a Cholesky: the inertia test); otherwise */
    elastori__r zero_tol;             /* nonzero: more than zero_tol in magnitude */
    unsigned char *bin;
    elastori__r *top_part;            /* two workers: the second bin's updates of the top's blocks (elastori__top_updates) */
    elastori__sp_work work[2];
} elastori__sparse;

/* The folding solver's factor of the energy's Hessian S on the vertex graph (sparse back-end,
   flat sheets; see "Sparse back-end: the energy's Newton step"): S = L D L^T by the KKT
   factor's supernodal code, over the scalar unknowns 3 k + i (coordinate i of vertex order[k],
   the elimination order), with positive pivots required (the inertia test) or counted. */
typedef struct elastori__vchol {
    int *order, *pinv;       /* V: the vertices in elimination order (nested dissection), its inverse */
    elastori__sparse *sp;    /* S's pattern (lower triangle, column by column), supernodes and factor; N = 3 V */
    elastori__r *S;          /* 9 per neighbour entry (nb): the block (row u, column nb[p]) of S */
    elastori__r *b;          /* 3 V: right-hand side and solution */
    elastori__r *rho, *rfull, *acc_rows, *dz; /* full rows (3), n: refinement's residual, the step's, the pins'
                                                 coupling, a correction */
    elastori__r *hb;         /* 4 per hinge: the sparse second-order start's hinge gradients along the normal */
    elastori__r *keep;       /* 2 n: the flat state and the sparse start's equilibrium (elastori__descend) */
} elastori__vchol;

/* The matrix-free back-end's storage: the dual (warm start), Krylov vectors over the rows
   (y, r, p, q) and the unknowns (v, w, t), the row scaling 1 / |row of C|. */
typedef struct elastori__cg {
    elastori__r *y, *r, *p, *q, *scale, *v, *w, *t;
    int iterations_cap;
} elastori__cg;


struct elastori_model {
    int nv, ne, nt, nh;      /* vertices, edges, triangles, hinges (interior edges) */
    int nrigid, nactive;     /* rigid hinges; hinges with k > 0 (not rigid) */
    int n;                   /* unknowns 3 nv + ne + nrigid */
    int max_anchors, nanchors, nsupports;
    int *tri;                /* 3 nt */
    int *edge_v;             /* 2 ne */
    int *edge_hinge;         /* ne: hinge index or -1 on the boundary */
    elastori_edge_kind *edge_kind;
    elastori__r *edge_k;     /* caller's stiffness */
    elastori__r *edge_rest;  /* rest angle, radians, FOLD sign */
    elastori__r *l0;         /* rest length, internal units */
    elastori__hinge *hinge;  /* nh */
    elastori__r *rho;        /* nh: tracked (unwrapped) fold angle, radians */
    int *active;             /* hinge indices with k > 0, not rigid */
    int *rigid;              /* hinge indices of rigid hinges */
    unsigned char *support;  /* nv */
    unsigned char *freed;    /* nv: supports released during a fold's soft stages (elastori__descend) */
    int *anchor_of;          /* nv: anchor slot or -1 */
    int *anchor_vertex;      /* max_anchors */
    elastori__r *anchor_p;   /* 3 max_anchors, internal units */
    unsigned char *dragged;  /* nv */
    elastori__r *drag_p;     /* 3 nv, internal units */
    elastori__r *z;          /* n: the state */
    elastori__r lbar, kref, origin[3];
    elastori__r scale;       /* force-density scale s of the current state */
    /* Jacobian blocks (see the Jacobian section) */
    int *nb_start, *nb, nnb;
    int *nb_blk, nblk;         /* per neighbour entry: its stored block, or -1 - the block stored transposed */
    int *vedge_start, *vedge;  /* edges at each vertex */
    int *edge_blk, *hinge_blk; /* stored blocks: (u,u), (v,v), (u,v) of each edge; the 10 pairs a <= b of each hinge
                                  (NULL for the matrix-free back-end, which looks them up) */
    elastori__r *xblk, *wvec, *gvec;
    elastori__r *xblk_part;  /* two workers (a split factor): the second half of the hinges' blocks (elastori__jacobian_blocks) */
    elastori__r *F_part;     /* two workers: the second half of the hinges' forces (elastori__forces) */
    /* workspace */
    elastori__r *z_backup, *z_keep, *z_trial, *r, *r_trial, *dz, *d0;
    elastori__r *z_prev;     /* actuation: the state one continuation step back (its secant predictor) */
    int m_max;               /* rows of C with every anchor slot in use */
    int solver;
    int factor_count;                  /* numeric factorizations so far (both back-ends) */
    int solve_stalled;                  /* the last minimum-norm solve stopped short of its tolerance */
    int took_doubled;                   /* the last correction took the doubled step (a singular root) */
    int singular_drag;                  /* so did the last drag's: the sparse solves follow ELASTORI__SINGULAR_DRAG_RULES */
    int flat_drag;                      /* a drag's correction near flat: sparse steps take the flat filter */
    elastori__r proven_share;           /* sparse: a proven lower bound of the last solve's |r + C dz| / |r| */
    elastori__r prox;                   /* descent: delta added to the Hessian's diagonal in C (0: the true C) */
    elastori__r prox_next;              /* descent: the delta of its next step */
    elastori__r newton_shift;           /* the energy's Newton: the shift its first step needed (the
                                           next call, a continuation step later, tries a tenth of
                                           it first: the shift itself, over-damping that step, led
                                           MIT_snowflake to other, unstable equilibria) */
    elastori__r soft;                   /* descent: 1 / kappa of soft bars, length rows g/l0 - soft w (0: exact) */
    elastori__r *fs;                    /* the second-order start's dense scratch (NULL: not reserved) */
    int *fs_int;                        /* its integers: edge pivots, free-vertex numbers */
    int fs_wanted;                      /* reserve it (elastori__flat_start_wanted of the desc) */
    int fs_prefer;                      /* a fold's last step converged with the equilibrated Newton only */
    int fold_may_halve;                 /* the fold's continuation step can still be halved */
    elastori__vchol vc;                 /* the energy's Cholesky (vc.S NULL: not reserved) */
    int vc_wanted;                      /* reserve it (elastori__vchol_wanted of the desc) */
    double (*clock)(void *);             /* the frame's clock and deadline (settings.time_budget) */
    void *clock_user;
    double deadline;
    elastori__qr qr;         /* dense back-end */
    elastori__sparse sp;     /* sparse back-end */
    elastori__cg cg;         /* matrix-free back-end */
    int workers;             /* desc.worker_count; with the host's task callbacks */
    elastori_enqueue_task_fn *enqueue_task;
    elastori_finish_task_fn *finish_task;
    void *task_user;
    size_t memory;
    const elastori_allocator *alloc_used;
    elastori_allocator alloc;
    int owns_memory;
    char error[224];
};

/* The stiffness, supports, anchors, scale or C's shift changed: the sparse back-end's kept
   factor no longer preconditions K, and the next factorization request refreshes it. */
static void elastori__drop_kept_factor(elastori_model *m) { m->sp.valid = 0; }

static elastori_result elastori__model_fail(elastori_model *m, elastori_result code, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    ELASTORI__VFORMAT(m->error, sizeof m->error, fmt, ap);
    va_end(ap);
    return code;
}

static int elastori__rows(const elastori_model *m) {
    return 3 * (m->nv - m->nsupports) + m->ne + 3 * m->nanchors + m->nrigid;
}
static int elastori__full_rows(const elastori_model *m); /* the products' numbering (see there) */

static elastori_settings elastori__settings(const elastori_settings *s) {
    elastori_settings o = elastori_default_settings();
    if (s) {
        if (s->tolerance > 0) o.tolerance = s->tolerance;
        if (s->max_newton > 0) o.max_newton = s->max_newton;
        if (s->sub_steps > 0) o.sub_steps = s->sub_steps;
        if (s->max_step > 0) o.max_step = s->max_step;
        if (s->force_density_scale > 0) o.force_density_scale = s->force_density_scale;
        if (s->rank_tolerance > 0) o.rank_tolerance = s->rank_tolerance;
        if (s->linear_tolerance > 0) o.linear_tolerance = s->linear_tolerance;
        o.plain_projection = s->plain_projection;
        if (s->max_iterations > 0) o.max_iterations = s->max_iterations;
        o.clock = s->clock;
        o.clock_user = s->clock_user;
        if (s->time_budget > 0) o.time_budget = s->time_budget;
        o.stability = s->stability;
    }
    return o;
}

ELASTORI_DEF elastori_settings elastori_default_settings(void) {
    elastori_settings s;
    memset(&s, 0, sizeof s);
#ifdef ELASTORI_FLOAT
    s.tolerance = 2e-5f;
    s.rank_tolerance = 1e-5f;
    s.linear_tolerance = 1e-5f;
#else
    s.tolerance = 1e-12;
    s.rank_tolerance = 1e-10;
    s.linear_tolerance = 1e-12;
#endif
    s.max_newton = 20;
    s.max_iterations = 20000;
    s.sub_steps = 1;
    s.max_step = (elastori__r)0.1;
    s.force_density_scale = 1;
    return s;
}

ELASTORI_DEF const char *elastori_result_string(elastori_result r) {
    switch (r) {
    case ELASTORI_OK: return "ok";
    case ELASTORI_ERROR_INVALID_ARGUMENT: return "invalid argument";
    case ELASTORI_ERROR_INVALID_MESH: return "invalid mesh";
    case ELASTORI_ERROR_NON_FINITE: return "non-finite input";
    case ELASTORI_ERROR_OUT_OF_MEMORY: return "out of memory";
    case ELASTORI_ERROR_BUFFER_TOO_SMALL: return "buffer too small";
    case ELASTORI_ERROR_CAPACITY: return "capacity exceeded";
    }
    return "unknown result";
}

ELASTORI_DEF const char *elastori_status_string(elastori_status s) {
    switch (s) {
    case ELASTORI_STATUS_CONVERGED: return "converged";
    case ELASTORI_STATUS_MAX_NEWTON: return "max newton";
    case ELASTORI_STATUS_MAX_ITERATIONS: return "max iterations";
    case ELASTORI_STATUS_TIME_LIMIT: return "time limit";
    case ELASTORI_STATUS_STALLED: return "stalled";
    case ELASTORI_STATUS_UNDONE: return "undone";
    case ELASTORI_STATUS_INFEASIBLE: return "infeasible";
    case ELASTORI_STATUS_NON_FINITE: return "non-finite";
    }
    return "unknown status";
}

/* ---------------------------------------------------------------------------------------- */
/* Scenes                                                                                    */
/* ---------------------------------------------------------------------------------------- */

static elastori__r elastori__or(elastori__r v, elastori__r def) { return v != 0 ? v : def; }

ELASTORI_DEF elastori_result elastori_scene_counts(const elastori_scene_params *p, int *nv, int *nf, int *ni,
                                                   elastori_error *err) {
    long long v, f, idx;
    if (!p || !nv || !nf || !ni) return elastori__fail(err, ELASTORI_ERROR_INVALID_ARGUMENT, "scene: NULL argument");
    if (p->m < 1 || (p->kind != ELASTORI_SCENE_RIBBON && p->n < 1 && p->kind != ELASTORI_SCENE_FAN))
        return elastori__fail(err, ELASTORI_ERROR_INVALID_ARGUMENT, "scene: m = %d, n = %d must be >= 1", p->m, p->n);
    switch (p->kind) {
    case ELASTORI_SCENE_MIURA:
    case ELASTORI_SCENE_EGGBOX:
    case ELASTORI_SCENE_QUAD_GRID:
        v = (long long)(p->m + 1) * (p->n + 1); f = (long long)p->m * p->n; idx = 4 * f; break;
    case ELASTORI_SCENE_FAN: {
        long long rings = p->n > 0 ? p->n : 1;
        if (p->m < 2) return elastori__fail(err, ELASTORI_ERROR_INVALID_ARGUMENT, "scene: a fan needs m >= 2 rulings");
        v = 1 + rings * (p->m + 1); f = rings * p->m; idx = 3 * p->m + 4 * (rings - 1) * p->m; break;
    }
    case ELASTORI_SCENE_RIBBON:
        v = 2LL * (p->m + 1); f = p->m; idx = 4 * f; break;
    default:
        return elastori__fail(err, ELASTORI_ERROR_INVALID_ARGUMENT, "scene: unknown kind %d", (int)p->kind);
    }
    if (v > 100000000LL || idx > 400000000LL)
        return elastori__fail(err, ELASTORI_ERROR_INVALID_ARGUMENT, "scene: %lld vertices is too many", v);
    *nv = (int)v; *nf = (int)f; *ni = (int)idx;
    return ELASTORI_OK;
}

ELASTORI_DEF int elastori_scene_boundary(const elastori_scene_params *p, int *out, int cap) {
    int c = 0, i, j, m, n;
    if (!p || (p->kind != ELASTORI_SCENE_MIURA && p->kind != ELASTORI_SCENE_EGGBOX && p->kind != ELASTORI_SCENE_QUAD_GRID) || p->m < 1 ||
        p->n < 1)
        return -1;
    m = p->m; n = p->n;
#define ELASTORI__PUT(v) do { if (out && c < cap) out[c] = (v); ++c; } while (0)
    for (i = 0; i <= m; ++i) ELASTORI__PUT(i);
    for (j = 1; j <= n; ++j) ELASTORI__PUT(j * (m + 1) + m);
    for (i = m - 1; i >= 0; --i) ELASTORI__PUT(n * (m + 1) + i);
    for (j = n - 1; j >= 1; --j) ELASTORI__PUT(j * (m + 1));
#undef ELASTORI__PUT
    return c;
}

static void elastori__grid_quads(int m, int n, int *sizes, int *fv) {
    int i, j, q = 0;
    for (j = 0; j < n; ++j)
        for (i = 0; i < m; ++i, ++q) {
            int v00 = j * (m + 1) + i;
            sizes[q] = 4;
            fv[4 * q + 0] = v00; fv[4 * q + 1] = v00 + 1;
            fv[4 * q + 2] = v00 + m + 2; fv[4 * q + 3] = v00 + m + 1;
        }
}

ELASTORI_DEF elastori_result elastori_scene_generate(const elastori_scene_params *p, elastori_real *x, int *sizes,
                                                     int *fv, elastori_model_desc *desc, elastori_error *err) {
    int nv = 0, nf = 0, ni = 0, i, j, m, n;
    elastori_result res = elastori_scene_counts(p, &nv, &nf, &ni, err);
    if (res != ELASTORI_OK) return res;
    if (!x || !sizes || !fv || !desc) return elastori__fail(err, ELASTORI_ERROR_INVALID_ARGUMENT, "scene: NULL buffer");
    m = p->m; n = p->n;
    memset(desc, 0, sizeof *desc);
    switch (p->kind) {
    case ELASTORI_SCENE_MIURA: {
        elastori__r a = elastori__or(p->a, 1), b = elastori__or(p->b, 1);
        elastori__r g = elastori__or(p->sector_deg, 60) / ELASTORI__DEG;
        elastori__r t = p->flat ? 0 : elastori__or(p->tilt_deg, 30) / ELASTORI__DEG;
        elastori__r st = ELASTORI_SIN(t), ct = ELASTORI_COS(t), sg = ELASTORI_SIN(g), tg = ELASTORI_TAN(g);
        elastori__r root = ELASTORI_SQRT(1 + ct * ct * tg * tg);
        elastori__r H = a * st * sg, S = b * ct * tg / root, L = a * ELASTORI_SQRT(1 - st * st * sg * sg), V = b / root;
        for (j = 0; j <= n; ++j)
            for (i = 0; i <= m; ++i) {
                elastori__r *o = x + 3 * (j * (m + 1) + i);
                o[0] = (elastori__r)i * S; o[1] = (elastori__r)j * L + ((i & 1) ? V : 0); o[2] = (j & 1) ? H : 0;
            }
        elastori__grid_quads(m, n, sizes, fv);
        break;
    }
    case ELASTORI_SCENE_EGGBOX:
    case ELASTORI_SCENE_QUAD_GRID: {
        elastori__r pitch = elastori__or(p->pitch, 1);
        elastori__r h = p->kind == ELASTORI_SCENE_EGGBOX && !p->flat ? elastori__or(p->height, (elastori__r)0.4) : 0;
        for (j = 0; j <= n; ++j)
            for (i = 0; i <= m; ++i) {
                elastori__r *o = x + 3 * (j * (m + 1) + i);
                o[0] = (elastori__r)i * pitch; o[1] = (elastori__r)j * pitch; o[2] = h * (elastori__r)((i & 1) + (j & 1));
            }
        elastori__grid_quads(m, n, sizes, fv);
        if (p->kind == ELASTORI_SCENE_QUAD_GRID) desc->crease_stiffness = 1;
        break;
    }
    case ELASTORI_SCENE_FAN: {
        int rings = n > 0 ? n : 1, r, k, q = 0, c = 0;
        elastori__r R = elastori__or(p->radius, 1), span = elastori__or(p->span_deg, 180) / ELASTORI__DEG;
        x[0] = x[1] = x[2] = 0;
        for (r = 1; r <= rings; ++r)
            for (k = 0; k <= m; ++k) {
                elastori__r *o = x + 3 * (1 + (r - 1) * (m + 1) + k), ang = span * (elastori__r)k / (elastori__r)m;
                o[0] = R * (elastori__r)r / (elastori__r)rings * ELASTORI_COS(ang);
                o[1] = R * (elastori__r)r / (elastori__r)rings * ELASTORI_SIN(ang);
                o[2] = 0;
            }
        for (k = 0; k < m; ++k, ++q) { sizes[q] = 3; fv[c++] = 0; fv[c++] = 1 + k; fv[c++] = 2 + k; }
        for (r = 1; r < rings; ++r)
            for (k = 0; k < m; ++k, ++q) {
                int in = 1 + (r - 1) * (m + 1) + k, out = in + m + 1;
                sizes[q] = 4; fv[c++] = in; fv[c++] = out; fv[c++] = out + 1; fv[c++] = in + 1;
            }
        desc->crease_stiffness = 1;
        break;
    }
    case ELASTORI_SCENE_RIBBON: {
        elastori__r len = elastori__or(p->length, 10), wid = elastori__or(p->width, 1);
        elastori__r sk = ELASTORI_TAN(p->skew_deg / ELASTORI__DEG);
        for (j = 0; j <= 1; ++j)
            for (i = 0; i <= m; ++i) {
                elastori__r *o = x + 3 * (j * (m + 1) + i);
                o[0] = len * (elastori__r)i / (elastori__r)m + (elastori__r)j * wid * sk; o[1] = (elastori__r)j * wid; o[2] = 0;
            }
        elastori__grid_quads(m, 1, sizes, fv);
        desc->crease_stiffness = 1;
        break;
    }
    }
    desc->vertex_count = nv; desc->dim = 3; desc->coords = x;
    desc->face_count = nf; desc->face_sizes = sizes; desc->face_vertices = fv;
    return ELASTORI_OK;
}

/* ---------------------------------------------------------------------------------------- */
/* Model building: validation, triangulation, edges, hinges, rest constants                  */
/* ---------------------------------------------------------------------------------------- */

typedef struct elastori__counts {
    long long nt, nhalf, nrigid_max;
} elastori__counts;

/* enums may be narrow (-fshort-enums on ARM EABI): range checks go through an int */
static int elastori__in_range(int v, int lo, int hi) { return v >= lo && v <= hi; }

static elastori_result elastori__check_desc(const elastori_model_desc *d, elastori__counts *c, elastori_error *err) {
    long long off = 0;
    int f, i;
    if (!d) return elastori__fail(err, ELASTORI_ERROR_INVALID_ARGUMENT, "model: desc is NULL");
    if (d->vertex_count < 3)
        return elastori__fail(err, ELASTORI_ERROR_INVALID_MESH, "model: vertex_count = %d (need >= 3)", d->vertex_count);
    if (d->vertex_count > 50000000)
        return elastori__fail(err, ELASTORI_ERROR_INVALID_MESH, "model: vertex_count = %d is too large", d->vertex_count);
    if (d->dim != 2 && d->dim != 3) return elastori__fail(err, ELASTORI_ERROR_INVALID_ARGUMENT, "model: dim = %d (need 2 or 3)", d->dim);
    if (!d->coords || !d->face_vertices)
        return elastori__fail(err, ELASTORI_ERROR_INVALID_ARGUMENT, "model: coords or face_vertices is NULL");
    if (d->face_count < 1) return elastori__fail(err, ELASTORI_ERROR_INVALID_MESH, "model: face_count = %d (need >= 1)", d->face_count);
    if (d->max_anchors < 0 || d->max_anchors > d->vertex_count + 16)
        return elastori__fail(err, ELASTORI_ERROR_INVALID_ARGUMENT, "model: max_anchors = %d out of range", d->max_anchors);
    if (d->edge_count < 0 || (d->edge_count > 0 && !d->edge_vertices))
        return elastori__fail(err, ELASTORI_ERROR_INVALID_ARGUMENT, "model: edge_count = %d without edge_vertices", d->edge_count);
    if (d->diagonal_kind != ELASTORI_EDGE_DEFAULT && d->diagonal_kind != ELASTORI_EDGE_BENDING && d->diagonal_kind != ELASTORI_EDGE_RIGID)
        return elastori__fail(err, ELASTORI_ERROR_INVALID_ARGUMENT, "model: diagonal_kind must be BENDING or RIGID");
    if (!elastori__finite(d->crease_stiffness) || d->crease_stiffness < 0 || !elastori__finite(d->bending_stiffness) ||
        d->bending_stiffness < 0)
        return elastori__fail(err, ELASTORI_ERROR_INVALID_ARGUMENT, "model: crease/bending stiffness must be finite and >= 0");
    if (!elastori__in_range((int)d->solver, ELASTORI_SOLVER_AUTO, ELASTORI_SOLVER_CG))
        return elastori__fail(err, ELASTORI_ERROR_INVALID_ARGUMENT, "model: unknown solver %d", (int)d->solver);
    if (d->worker_count < 0 || d->worker_count > 1024 || (d->worker_count >= 2 && (!d->enqueue_task || !d->finish_task)))
        return elastori__fail(err, ELASTORI_ERROR_INVALID_ARGUMENT,
                              "model: worker_count = %d needs 0..1024, and enqueue_task and finish_task from 2 on", d->worker_count);
    c->nt = 0; c->nrigid_max = 0;
    for (f = 0; f < d->face_count; ++f) {
        int k = d->face_sizes ? d->face_sizes[f] : 3, a;
        if (k < 3 || k > 1000000) return elastori__fail(err, ELASTORI_ERROR_INVALID_MESH, "model: face %d has %d corners", f, k);
        for (a = 0; a < k; ++a) {
            int v = d->face_vertices[off + a];
            if (v < 0 || v >= d->vertex_count)
                return elastori__fail(err, ELASTORI_ERROR_INVALID_MESH, "model: face %d corner %d names vertex %d (have %d)", f, a, v,
                                      d->vertex_count);
            /* (repeats further apart are found by the build, elastori__check_corners, in linear time) */
            if (a > 0 && d->face_vertices[off + a - 1] == v)
                return elastori__fail(err, ELASTORI_ERROR_INVALID_MESH, "model: face %d names vertex %d twice", f, v);
        }
        c->nt += k - 2;
        if (d->diagonal_kind == ELASTORI_EDGE_RIGID) c->nrigid_max += k - 3;
        off += k;
        if (off > 400000000LL) return elastori__fail(err, ELASTORI_ERROR_INVALID_MESH, "model: the faces have more than 4e8 corners");
        if (c->nt > 100000000LL) return elastori__fail(err, ELASTORI_ERROR_INVALID_MESH, "model: too many triangles");
    }
    for (i = 0; i < d->edge_count; ++i) {
        int u = d->edge_vertices[2 * i], v = d->edge_vertices[2 * i + 1];
        if (u < 0 || v < 0 || u >= d->vertex_count || v >= d->vertex_count || u == v)
            return elastori__fail(err, ELASTORI_ERROR_INVALID_MESH, "model: edge override %d names vertices %d, %d", i, u, v);
        if (d->edge_kinds && !elastori__in_range((int)d->edge_kinds[i], ELASTORI_EDGE_DEFAULT, ELASTORI_EDGE_RIGID))
            return elastori__fail(err, ELASTORI_ERROR_INVALID_ARGUMENT, "model: edge override %d has unknown kind %d", i,
                                  (int)d->edge_kinds[i]);
        if (d->edge_kinds && d->edge_kinds[i] == ELASTORI_EDGE_RIGID) c->nrigid_max++;
        if (d->edge_stiffness && (!elastori__finite(d->edge_stiffness[i]) || d->edge_stiffness[i] < 0))
            return elastori__fail(err, ELASTORI_ERROR_INVALID_ARGUMENT, "model: edge override %d: stiffness must be finite and >= 0", i);
        if (d->edge_rest_angle && d->edge_rest_angle[i] == d->edge_rest_angle[i] &&
            (!elastori__finite(d->edge_rest_angle[i]) || ELASTORI_FABS(d->edge_rest_angle[i]) > 360))
            return elastori__fail(err, ELASTORI_ERROR_INVALID_ARGUMENT,
                                  "model: edge override %d: rest angle must be finite, |angle| <= 360 (NaN: its angle in coords)", i);
    }
    /* every vertex must be a corner of some face: more vertices than corners cannot be (said
       before anything is allocated; which vertex, the build says) */
    if ((long long)d->vertex_count > off)
        return elastori__fail(err, ELASTORI_ERROR_INVALID_MESH,
                              "model: %d vertices but the faces have %lld corners: some vertices are in no face", d->vertex_count, off);
    for (i = 0; i < d->dim * d->vertex_count; ++i)
        if (!elastori__finite(d->coords[i]))
            return elastori__fail(err, ELASTORI_ERROR_NON_FINITE, "model: coords of vertex %d are not finite", i / d->dim);
    c->nhalf = 3 * c->nt;
    return ELASTORI_OK;
}

/* A vertex named twice by one face, and a vertex in no face, in one pass over the corners
   with a mark per vertex (scratch of nv ints). */
static elastori_result elastori__check_corners(const elastori_model_desc *d, int *mark, elastori_error *err) {
    long long off = 0;
    int f, a, v;
    for (v = 0; v < d->vertex_count; ++v) mark[v] = -1;
    for (f = 0; f < d->face_count; ++f) {
        int k = d->face_sizes ? d->face_sizes[f] : 3;
        for (a = 0; a < k; ++a) {
            v = d->face_vertices[off + a];
            if (mark[v] == f) return elastori__fail(err, ELASTORI_ERROR_INVALID_MESH, "model: face %d names vertex %d twice", f, v);
            mark[v] = f;
        }
        off += k;
    }
    for (v = 0; v < d->vertex_count; ++v)
        if (mark[v] < 0) return elastori__fail(err, ELASTORI_ERROR_INVALID_MESH, "model: vertex %d is in no face", v);
    return ELASTORI_OK;
}

/* Lays out the model's arrays in the arena; with a NULL base it only counts. The same
   functions size and build, so the two cannot disagree. */
static void elastori__layout(elastori_model *m, elastori__arena *a, int nv, int ne, int nt, int nh, int nrigid, int max_anchors,
                             elastori_solver solver) {
    int n = 3 * nv + ne + nrigid;
    int m_max = 3 * nv + ne + 3 * max_anchors + nrigid;
    m->tri = (int *)elastori__take(a, (size_t)3 * (size_t)nt, sizeof(int));
    m->edge_v = (int *)elastori__take(a, (size_t)2 * (size_t)ne, sizeof(int));
    m->edge_hinge = (int *)elastori__take(a, (size_t)ne, sizeof(int));
    m->edge_kind = (elastori_edge_kind *)elastori__take(a, (size_t)ne, sizeof(elastori_edge_kind));
    m->edge_k = (elastori__r *)elastori__take(a, (size_t)ne, sizeof(elastori__r));
    m->edge_rest = (elastori__r *)elastori__take(a, (size_t)ne, sizeof(elastori__r));
    m->l0 = (elastori__r *)elastori__take(a, (size_t)ne, sizeof(elastori__r));
    m->hinge = (elastori__hinge *)elastori__take(a, (size_t)nh, sizeof(elastori__hinge));
    m->rho = (elastori__r *)elastori__take(a, (size_t)nh, sizeof(elastori__r));
    m->active = (int *)elastori__take(a, (size_t)nh, sizeof(int));
    m->rigid = (int *)elastori__take(a, (size_t)(nrigid > 0 ? nrigid : 1), sizeof(int));
    m->support = (unsigned char *)elastori__take(a, (size_t)nv, 1);
    m->freed = (unsigned char *)elastori__take(a, (size_t)nv, 1);
    m->anchor_of = (int *)elastori__take(a, (size_t)nv, sizeof(int));
    m->anchor_vertex = (int *)elastori__take(a, (size_t)max_anchors + 1, sizeof(int));
    m->anchor_p = (elastori__r *)elastori__take(a, (size_t)3 * ((size_t)max_anchors + 1), sizeof(elastori__r));
    m->dragged = (unsigned char *)elastori__take(a, (size_t)nv, 1);
    m->drag_p = (elastori__r *)elastori__take(a, (size_t)3 * (size_t)nv, sizeof(elastori__r));
    m->z = (elastori__r *)elastori__take(a, (size_t)n, sizeof(elastori__r));
    m->nv = nv; m->ne = ne; m->nrigid = nrigid; m->max_anchors = max_anchors;
    m->n = n;
    m->m_max = m_max;
    m->solver = (int)solver;
}

/* The second-order start's scratch (see "Folding off the flat sheet"): the in-plane rigidity
   matrix R^T (2 V x E, factored in place), the Hessian (V x V), the constraint gradients (at
   most E x V), two saved states (n each), vectors, and C transposed for its Newton (n x m_max). */
static size_t elastori__flat_start_reals(int nv, int ne, int n, int m_max) {
    size_t V = (size_t)nv, E = (size_t)ne, N = (size_t)n, M = (size_t)m_max;
    return 2 * V * E + V * V + E * V + 12 * V + 12 * E + N * M + 6 * M + 5 * N + 16;
}

/* The solvers' workspace: vectors over the unknowns and the rows, and each back-end's storage
   (the sparse factor is laid out by its analysis). Not touched while the model is built. */
static void elastori__layout_workspace(elastori_model *m, elastori__arena *a) {
    int n = m->n, m_max = m->m_max;
    if (m->fs_wanted) {
        m->fs = (elastori__r *)elastori__take(a, elastori__flat_start_reals(m->nv, m->ne, n, m_max), sizeof(elastori__r));
        m->fs_int = (int *)elastori__take(a, (size_t)m->ne + 2 * (size_t)m->nv + (size_t)m_max + 1, sizeof(int));
    }
    m->z_backup = (elastori__r *)elastori__take(a, (size_t)n, sizeof(elastori__r));
    m->z_keep = (elastori__r *)elastori__take(a, (size_t)n, sizeof(elastori__r));
    m->z_prev = (elastori__r *)elastori__take(a, (size_t)n, sizeof(elastori__r));
    m->z_trial = (elastori__r *)elastori__take(a, (size_t)n, sizeof(elastori__r));
    m->dz = (elastori__r *)elastori__take(a, (size_t)n, sizeof(elastori__r));
    m->d0 = (elastori__r *)elastori__take(a, (size_t)n, sizeof(elastori__r));
    m->r = (elastori__r *)elastori__take(a, (size_t)m_max, sizeof(elastori__r));
    m->r_trial = (elastori__r *)elastori__take(a, (size_t)m_max, sizeof(elastori__r));
    if (m->solver == ELASTORI_SOLVER_CG) {
        size_t rows = (size_t)elastori__full_rows(m);
        m->cg.y = (elastori__r *)elastori__take(a, rows, sizeof(elastori__r));
        m->cg.r = (elastori__r *)elastori__take(a, rows, sizeof(elastori__r));
        m->cg.scale = (elastori__r *)elastori__take(a, rows, sizeof(elastori__r));
        m->cg.p = (elastori__r *)elastori__take(a, rows, sizeof(elastori__r));
        m->cg.q = (elastori__r *)elastori__take(a, rows, sizeof(elastori__r));
        m->cg.v = (elastori__r *)elastori__take(a, (size_t)n, sizeof(elastori__r));
        m->cg.w = (elastori__r *)elastori__take(a, (size_t)n, sizeof(elastori__r));
        m->cg.t = (elastori__r *)elastori__take(a, (size_t)n, sizeof(elastori__r));
        return;
    }
    if (m->solver != ELASTORI_SOLVER_DENSE) return;
    /* dense back-end */
    if (n > 0 && (size_t)m_max > ((size_t)-1) / sizeof(elastori__r) / (size_t)n) { a->overflow = 1; return; }
    m->qr.CT = (elastori__r *)elastori__take(a, (size_t)n * (size_t)m_max, sizeof(elastori__r));
    m->qr.tau = (elastori__r *)elastori__take(a, (size_t)m_max, sizeof(elastori__r));
    m->qr.norm = (elastori__r *)elastori__take(a, (size_t)m_max, sizeof(elastori__r));
    m->qr.norm0 = (elastori__r *)elastori__take(a, (size_t)m_max, sizeof(elastori__r));
    m->qr.work = (elastori__r *)elastori__take(a, (size_t)n + (size_t)m_max, sizeof(elastori__r)); /* BLAS: v and w */
    m->qr.perm = (int *)elastori__take(a, (size_t)m_max, sizeof(int));
    if (m_max >= ELASTORI__QR_BLOCK_MIN) { /* the blocked QR's T, W and (tiled builds) packed panel */
        size_t packed = 0;
#ifdef ELASTORI__TILE
        packed = (size_t)n;
#endif
        m->qr.blk = (elastori__r *)elastori__take(a, (size_t)ELASTORI__QR_NB * ((size_t)ELASTORI__QR_NB + (size_t)m_max + packed),
                                                  sizeof(elastori__r));
    }
}

/* Scratch used only while the edges are found: one bucket entry per half-edge. */
typedef struct elastori__half {
    int hi, tri, corner, is_side;
} elastori__half;

static int elastori__max_anchors(const elastori_model_desc *d) { return d->max_anchors > 0 ? d->max_anchors : 16; }

#define ELASTORI__FLAT_START_VERTICES 128 /* flat_start 0: the largest sheet that reserves the start's scratch */

/* The coords lie in a plane (within 1e-9 of their extent). */
static int elastori__planar_coords(const elastori_model_desc *d) {
    const elastori_real *x = d->coords;
    elastori__r far = 0, off = 0, e1[3], e2[3], nrm[3], ext;
    int i, k, a = 0, b = 0;
    if (d->dim == 2) return 1;
    for (i = 1; i < d->vertex_count; ++i) { /* the farthest vertex from the first, then from their line */
        elastori__r dd = 0;
        for (k = 0; k < 3; ++k) dd += (x[3 * i + k] - x[k]) * (x[3 * i + k] - x[k]);
        if (dd > far) { far = dd; a = i; }
    }
    if (far == 0) return 0;
    for (k = 0; k < 3; ++k) e1[k] = x[3 * a + k] - x[k];
    for (i = 1; i < d->vertex_count; ++i) {
        elastori__r u[3], c[3];
        for (k = 0; k < 3; ++k) u[k] = x[3 * i + k] - x[k];
        elastori__cross(c, e1, u);
        if (elastori__dot(c, c) > off) { off = elastori__dot(c, c); b = i; }
    }
    if (off == 0) return 0;
    for (k = 0; k < 3; ++k) e2[k] = x[3 * b + k] - x[k];
    elastori__cross(nrm, e1, e2);
    ext = ELASTORI_SQRT(far);
    {
        elastori__r nn = elastori__vnorm(nrm, 3);
        for (k = 0; k < 3; ++k) nrm[k] /= nn;
    }
    for (i = 0; i < d->vertex_count; ++i) {
        elastori__r h = 0;
        for (k = 0; k < 3; ++k) h += (x[3 * i + k] - x[k]) * nrm[k];
        if (ELASTORI_FABS(h) > (elastori__r)1e-9 * ext) return 0;
    }
    return 1;
}

/* flat_start 0: planar coords and V small enough for the dense start */
static int elastori__flat_start_wanted(const elastori_model_desc *d) {
    if (d->flat_start) return d->flat_start > 0;
    return d->vertex_count <= ELASTORI__FLAT_START_VERTICES && elastori__planar_coords(d);
}

/* The sparse back-end's energy Cholesky: for every sheet that may fold off the flat state
   (flat_start 0: planar coords, any size; 1: always; -1: never) */
static int elastori__vchol_wanted(const elastori_model_desc *d) {
    if (d->solver != ELASTORI_SOLVER_SPARSE) return 0;
    if (d->flat_start) return d->flat_start > 0;
    return elastori__planar_coords(d);
}

static elastori_result elastori__size_bound(const elastori_model_desc *desc, size_t *bytes, elastori_error *err) {
    elastori__counts c;
    elastori_model tmp;
    elastori__arena a;
    size_t scratch;
    elastori_result res;
    if (!bytes) return elastori__fail(err, ELASTORI_ERROR_INVALID_ARGUMENT, "model_size: bytes is NULL");
    res = elastori__check_desc(desc, &c, err);
    if (res != ELASTORI_OK) return res;
    memset(&a, 0, sizeof a);
    memset(&tmp, 0, sizeof tmp);
    tmp.fs_wanted = elastori__flat_start_wanted(desc);
    (void)elastori__take(&a, 1, sizeof(elastori_model));
    /* edges <= half-edges, interior edges <= half-edges / 2: an upper bound for any mesh */
    elastori__layout(&tmp, &a, desc->vertex_count, (int)c.nhalf, (int)c.nt, (int)(c.nhalf / 2),
                     (int)(c.nrigid_max < c.nhalf / 2 ? c.nrigid_max : c.nhalf / 2), elastori__max_anchors(desc), desc->solver);
    elastori__layout_workspace(&tmp, &a);
    scratch = (size_t)(desc->vertex_count + 1) * sizeof(int) * 2 + (size_t)c.nhalf * (sizeof(elastori__half) + sizeof(int)) + 64;
    /* the edge numbering's sorts (order, tmp, count) and the bow-tie count, while the topology is built */
    scratch += ((size_t)2 * (size_t)c.nhalf + (size_t)2 * (size_t)desc->vertex_count + 2) * sizeof(int) + 32;
    {
        /* Jacobian blocks: vertex pairs <= V + 2 E + 2 H (edges both ways, wing pairs of hinges) */
        size_t V = (size_t)desc->vertex_count, E = (size_t)c.nhalf, H = (size_t)c.nhalf / 2, R = (size_t)c.nrigid_max;
        size_t nnb = V + 3 * E;
        scratch += (4 * V + 4 * H + 4 * E + 8) * sizeof(int) + nnb * (2 * sizeof(int) + 9 * sizeof(elastori__r)) +
                   (3 * E + 10 * H) * sizeof(int) + (3 * E + 12 * R + 12) * sizeof(elastori__r) + 64;
    }
    if (a.overflow || a.used > ((size_t)-1) - scratch)
        return elastori__fail(err, ELASTORI_ERROR_INVALID_MESH, "model_size: size overflows");
    *bytes = a.used + scratch;
    return ELASTORI_OK;
}

/* Triangulates the faces into m->tri and records, per triangle corner, whether the edge leaving
   it is a side of the input polygon (1) or an added diagonal (0). */
static void elastori__triangulate(const elastori_model_desc *d, int *tri, unsigned char *side) {
    long long off = 0;
    int f, t = 0, k, i;
    for (f = 0; f < d->face_count; ++f) {
        const int *fv = d->face_vertices + off;
        k = d->face_sizes ? d->face_sizes[f] : 3;
        for (i = 1; i + 1 < k; ++i, ++t) {
            tri[3 * t] = fv[0]; tri[3 * t + 1] = fv[i]; tri[3 * t + 2] = fv[i + 1];
            side[3 * t] = (unsigned char)(i == 1);         /* fv0 -> fvi */
            side[3 * t + 1] = 1;                           /* fvi -> fvi+1 */
            side[3 * t + 2] = (unsigned char)(i + 2 == k); /* fvi+1 -> fv0 */
        }
        off += k;
    }
}

static void elastori__load_point(const elastori_model_desc *d, int v, elastori__r *p) {
    p[0] = d->coords[d->dim * v]; p[1] = d->coords[d->dim * v + 1]; p[2] = d->dim == 3 ? d->coords[d->dim * v + 2] : 0;
}

static elastori__r elastori__hinge_c_rest(const elastori__r *x, const int *v);

static void elastori__refresh_active(elastori_model *m) {
    int h;
    m->nactive = 0;
    for (h = 0; h < m->nh; ++h) {
        int e = m->hinge[h].edge;
        if (m->edge_kind[e] != ELASTORI_EDGE_RIGID && m->edge_k[e] > 0) m->active[m->nactive++] = h;
    }
}

static elastori__r elastori__fold_angle(const elastori__r *x, const int *v, elastori__r ref);
static elastori_result elastori__build_blocks(elastori_model *m, elastori__arena *a);
static int elastori__hinge_has_blocks(const elastori_model *m, int h);
static elastori_result elastori__sparse_analyse(elastori_model *m, elastori__arena *a);
static elastori_result elastori__vchol_analyse(elastori_model *m, elastori__arena *a, const int *order);

/* Builds the model into the arena; on failure returns the error and the arena content is junk. */
/* Edge numbers of the half-edges, bucketed by their lower vertex (positions bucket_start[lo]
   .. bucket_start[lo + 1]): half-edges with the same hi in a bucket are one edge, numbered in
   the order of their first half-edge. A stable counting sort by hi, then one by bucket, puts
   each bucket's half-edges in order of hi; a group's first member (its smallest position) is
   its representative, and a pass in position order numbers the representatives. Linear in
   the half-edges but for the bucket look-up (a binary search); scratch: order, tmp (nhalf)
   and count (nv + 1). */
static int elastori__bucket_of(const int *bucket_start, int nv, int p) {
    int lo = 0, hi = nv; /* the last b with bucket_start[b] <= p */
    while (hi - lo > 1) { int mid = lo + (hi - lo) / 2; if (bucket_start[mid] <= p) lo = mid; else hi = mid; }
    return lo;
}

static int elastori__number_edges(const elastori__half *half, const int *bucket_start, int nv, int nhalf, int *order, int *tmp, int *count,
                                  int *edge_of_half) {
    int i, q, b, ne = 0;
    memset(count, 0, ((size_t)nv + 1) * sizeof(int));
    for (q = 0; q < nhalf; ++q) count[half[q].hi + 1]++;
    for (i = 0; i < nv; ++i) count[i + 1] += count[i];
    for (q = 0; q < nhalf; ++q) tmp[count[half[q].hi]++] = q;
    for (b = 0; b < nv; ++b) count[b] = bucket_start[b];
    for (i = 0; i < nhalf; ++i) order[count[elastori__bucket_of(bucket_start, nv, tmp[i])]++] = tmp[i];
    for (b = 0; b < nv; ++b)
        for (i = bucket_start[b]; i < bucket_start[b + 1]; ++i) {
            int p = order[i];
            edge_of_half[p] = i > bucket_start[b] && half[order[i - 1]].hi == half[p].hi ? edge_of_half[order[i - 1]] : p;
        }
    for (q = 0; q < nhalf; ++q) edge_of_half[q] = edge_of_half[q] == q ? ne++ : edge_of_half[edge_of_half[q]];
    return ne;
}

/* The face that fan triangulation turned into triangle t (for messages). */
static int elastori__face_of_triangle(const elastori_model_desc *d, int t) {
    int f, first = 0;
    for (f = 0; f < d->face_count; ++f) {
        first += (d->face_sizes ? d->face_sizes[f] : 3) - 2;
        if (t < first) return f;
    }
    return -1;
}

/* The topology's scratch while a model is built, taken from the arena's top: the half-edges
   bucketed by their lower vertex, the edge of each, and each edge's two half-edges. */
typedef struct elastori__topology {
    int nv, nt, nhalf, ne, nh;
    int *tri;            /* 3 nt: the fan-triangulated faces */
    unsigned char *side; /* nhalf: the half-edge is a side of its face's polygon */
    int *bucket_start;   /* nv + 2 */
    elastori__half *half;
    int *edge_of_half;
    int *first_half;     /* 2 ne: an edge's half-edges as slots 3 t + corner (-1: none, a boundary edge) */
} elastori__topology;

#define ELASTORI__TOO_SMALL(a, err) \
    elastori__fail(err, ELASTORI_ERROR_BUFFER_TOO_SMALL, "model: buffer of %lu bytes is too small", (unsigned long)(a)->size)

/* The half-edge (slot 3 t + corner) of triangle t's side from corner to corner + 1: its end. */
static int elastori__slot_end(const int *tri, int slot) { return tri[3 * (slot / 3) + (slot % 3 + 1) % 3]; }
static int elastori__slot_wing(const int *tri, int slot) { return tri[3 * (slot / 3) + (slot % 3 + 2) % 3]; }

/* Triangulates the faces and numbers the edges: half-edges bucketed by their lower vertex
   (a counting sort), then within a bucket equal upper vertices are one edge
   (elastori__number_edges, linear time). */
static elastori_result elastori__find_edges(const elastori_model_desc *d, elastori__arena *a, elastori__topology *tp, elastori_error *err) {
    int nv = tp->nv, nhalf = tp->nhalf, i;
    elastori_result corners;
    tp->bucket_start = (int *)elastori__take_scratch(a, (size_t)nv + 2, sizeof(int));
    tp->half = (elastori__half *)elastori__take_scratch(a, (size_t)nhalf, sizeof(elastori__half));
    tp->edge_of_half = (int *)elastori__take_scratch(a, (size_t)nhalf, sizeof(int));
    tp->side = (unsigned char *)elastori__take_scratch(a, (size_t)nhalf, 1);
    tp->tri = (int *)elastori__take_scratch(a, (size_t)3 * (size_t)tp->nt, sizeof(int));
    if (a->overflow) return ELASTORI__TOO_SMALL(a, err);
    corners = elastori__check_corners(d, tp->tri, err); /* tri (3 nt >= nv ints) as the marks */
    if (corners != ELASTORI_OK) return corners;
    elastori__triangulate(d, tp->tri, tp->side);
    memset(tp->bucket_start, 0, ((size_t)nv + 2) * sizeof(int));
    for (i = 0; i < nhalf; ++i) {
        int u = tp->tri[i], w = elastori__slot_end(tp->tri, i);
        tp->bucket_start[(u < w ? u : w) + 2]++;
    }
    for (i = 0; i < nv; ++i) tp->bucket_start[i + 2] += tp->bucket_start[i + 1];
    for (i = 0; i < nhalf; ++i) {
        int u = tp->tri[i], w = elastori__slot_end(tp->tri, i);
        int lo = u < w ? u : w, slot = tp->bucket_start[lo + 1]++;
        elastori__half *h = &tp->half[slot];
        h->hi = u < w ? w : u; h->tri = i / 3; h->corner = i % 3; h->is_side = tp->side[i];
    }
    {
        size_t top = a->top;
        int *order = (int *)elastori__take_scratch(a, (size_t)nhalf, sizeof(int));
        int *tmp = (int *)elastori__take_scratch(a, (size_t)nhalf, sizeof(int));
        int *count = (int *)elastori__take_scratch(a, (size_t)nv + 1, sizeof(int));
        if (a->overflow) return ELASTORI__TOO_SMALL(a, err);
        tp->ne = elastori__number_edges(tp->half, tp->bucket_start, nv, nhalf, order, tmp, count, tp->edge_of_half);
        a->top = top;
    }
    return ELASTORI_OK;
}

/* Pairs each edge's half-edges (at most two: manifold), with consistent orientation and no
   triangle twice; counts the hinges (edges with two); refuses bow-tie vertices. */
static elastori_result elastori__pair_halves(const elastori_model_desc *d, elastori__arena *a, elastori__topology *tp,
                                             elastori_error *err) {
    const int *tri = tp->tri;
    int e, i, ne = tp->ne;
    tp->first_half = (int *)elastori__take_scratch(a, (size_t)ne * 2, sizeof(int));
    if (a->overflow) return ELASTORI__TOO_SMALL(a, err);
    for (e = 0; e < 2 * ne; ++e) tp->first_half[e] = -1;
    tp->nh = 0;
    for (i = 0; i < tp->nhalf; ++i) {
        int q = tp->edge_of_half[i], slot = 3 * tp->half[i].tri + tp->half[i].corner, s0 = tp->first_half[2 * q];
        if (s0 < 0) tp->first_half[2 * q] = slot;
        else if (tp->first_half[2 * q + 1] < 0) {
            if (elastori__slot_wing(tri, s0) == elastori__slot_wing(tri, slot))
                return elastori__fail(err, ELASTORI_ERROR_INVALID_MESH, "model: faces %d and %d are the same triangle (%d, %d, %d) twice",
                                      elastori__face_of_triangle(d, s0 / 3), elastori__face_of_triangle(d, slot / 3), tri[3 * (s0 / 3)],
                                      tri[3 * (s0 / 3) + 1], tri[3 * (s0 / 3) + 2]);
            if (tri[s0] == tri[slot])
                return elastori__fail(err, ELASTORI_ERROR_INVALID_MESH,
                                      "model: triangles %d and %d have opposite orientation across edge %d-%d", s0 / 3, slot / 3, tri[s0],
                                      elastori__slot_end(tri, s0));
            tp->first_half[2 * q + 1] = slot;
            tp->nh++;
        } else
            return elastori__fail(err, ELASTORI_ERROR_INVALID_MESH, "model: edge %d-%d is shared by more than two triangles (non-manifold)",
                                  tri[slot], elastori__slot_end(tri, slot));
    }
    {
        /* a vertex where two fans of triangles meet (a bow-tie) has more than two boundary edges */
        size_t top = a->top;
        int *nbound = (int *)elastori__take_scratch(a, (size_t)tp->nv, sizeof(int));
        if (a->overflow) return ELASTORI__TOO_SMALL(a, err);
        memset(nbound, 0, (size_t)tp->nv * sizeof(int));
        for (e = 0; e < ne; ++e)
            if (tp->first_half[2 * e + 1] < 0) {
                int s0 = tp->first_half[2 * e], u = tri[s0], w = elastori__slot_end(tri, s0);
                if (++nbound[u] > 2 || ++nbound[w] > 2)
                    return elastori__fail(err, ELASTORI_ERROR_INVALID_MESH,
                                          "model: vertex %d joins two fans of triangles (a bow-tie: the sheet pinches there)",
                                          nbound[u] > 2 ? u : w);
            }
        a->top = top;
    }
    return ELASTORI_OK;
}

/* Each edge's kind (boundary, crease: a side of a face's polygon, or the diagonal kind) with
   the desc's overrides applied; override[e] is the override that names edge e, or -1; nrigid
   the number of rigid hinges. */
static elastori_result elastori__edge_kinds(const elastori_model_desc *d, elastori__arena *a, const elastori__topology *tp,
                                            elastori_edge_kind *kind, int *override, int *nrigid, elastori_error *err) {
    int e, i, ne = tp->ne;
    size_t top = a->top;
    unsigned char *is_side_edge = (unsigned char *)elastori__take_scratch(a, (size_t)ne, 1); /* any of its half-edges a side */
    if (a->overflow) return ELASTORI__TOO_SMALL(a, err);
    memset(is_side_edge, 0, (size_t)ne);
    for (i = 0; i < tp->nhalf; ++i) if (tp->half[i].is_side) is_side_edge[tp->edge_of_half[i]] = 1;
    *nrigid = 0;
    for (e = 0; e < ne; ++e) override[e] = -1;
    for (i = 0; i < d->edge_count; ++i) {
        int u = d->edge_vertices[2 * i], v = d->edge_vertices[2 * i + 1], lo = u < v ? u : v, hi = u < v ? v : u, q, found = -1;
        for (q = tp->bucket_start[lo]; q < tp->bucket_start[lo + 1]; ++q) if (tp->half[q].hi == hi) { found = tp->edge_of_half[q]; break; }
        if (found < 0)
            return elastori__fail(err, ELASTORI_ERROR_INVALID_MESH, "model: edge override %d (%d-%d) is not an edge of the faces", i, u, v);
        override[found] = i;
    }
    for (e = 0; e < ne; ++e) {
        elastori_edge_kind k;
        int interior = tp->first_half[2 * e + 1] >= 0, ov = override[e];
        if (!interior) k = ELASTORI_EDGE_BOUNDARY;
        else if (is_side_edge[e]) k = ELASTORI_EDGE_CREASE;
        else k = d->diagonal_kind == ELASTORI_EDGE_RIGID ? ELASTORI_EDGE_RIGID : ELASTORI_EDGE_BENDING;
        if (ov >= 0 && d->edge_kinds) {
            elastori_edge_kind want = d->edge_kinds[ov];
            if (want == ELASTORI_EDGE_RIGID && !interior)
                return elastori__fail(err, ELASTORI_ERROR_INVALID_MESH, "model: edge override %d asks a boundary edge to be rigid", ov);
            if (interior && want == ELASTORI_EDGE_BOUNDARY)
                return elastori__fail(err, ELASTORI_ERROR_INVALID_MESH,
                                      "model: edge %d-%d (override %d) is marked boundary (in FOLD: a cut, C) but two faces "
                                      "share it; a cut inside the sheet needs its vertices duplicated on one side",
                                      d->edge_vertices[2 * ov], d->edge_vertices[2 * ov + 1], ov);
            if (interior && want != ELASTORI_EDGE_DEFAULT) k = want;
        }
        kind[e] = k;
        if (k == ELASTORI_EDGE_RIGID) ++*nrigid;
    }
    a->top = top;
    return ELASTORI_OK;
}

/* The model's triangles, edges (vertices, kind, stiffness, rest angle) and hinges from the
   topology. A rest angle not given (or NaN) is marked -1000: the angle in coords, set later. */
static void elastori__fill_mesh(elastori_model *m, const elastori_model_desc *d, const elastori__topology *tp,
                                const elastori_edge_kind *kind, const int *override) {
    const int *tri = tp->tri;
    int e, nh = 0, nrigid = 0;
    memcpy(m->tri, tri, (size_t)3 * (size_t)tp->nt * sizeof(int));
    for (e = 0; e < tp->ne; ++e) {
        int s0 = tp->first_half[2 * e], ov = override[e];
        elastori__r k = 0;
        m->edge_v[2 * e] = tri[s0]; m->edge_v[2 * e + 1] = elastori__slot_end(tri, s0);
        m->edge_kind[e] = kind[e];
        if (kind[e] == ELASTORI_EDGE_CREASE) k = d->crease_stiffness;
        else if (kind[e] == ELASTORI_EDGE_BENDING) k = d->bending_stiffness > 0 ? d->bending_stiffness : 1;
        if (ov >= 0 && d->edge_stiffness) k = d->edge_stiffness[ov];
        m->edge_k[e] = kind[e] == ELASTORI_EDGE_BOUNDARY ? 0 : k;
        m->edge_rest[e] = (ov >= 0 && d->edge_rest_angle) ? d->edge_rest_angle[ov] / ELASTORI__DEG : -1000;
        if (m->edge_rest[e] != m->edge_rest[e]) m->edge_rest[e] = -1000;
        if (kind[e] == ELASTORI_EDGE_BOUNDARY) m->edge_rest[e] = 0;
    }
    /* hinges: a = edge start in the first triangle, c its wing; d the other wing */
    for (e = 0; e < tp->ne; ++e) {
        int s0 = tp->first_half[2 * e], s1 = tp->first_half[2 * e + 1];
        elastori__hinge *h = &m->hinge[nh];
        m->edge_hinge[e] = -1;
        if (s1 < 0) continue;
        h->edge = e;
        h->v[0] = tri[s0];
        h->v[1] = elastori__slot_end(tri, s0);
        h->v[2] = elastori__slot_wing(tri, s0);
        h->v[3] = elastori__slot_wing(tri, s1);
        if (m->edge_kind[e] == ELASTORI_EDGE_RIGID) m->rigid[nrigid++] = nh;
        m->edge_hinge[e] = nh++;
    }
}

/* The rest geometry in internal units: coords about their centroid, divided by the mean edge
   length lbar; refuses zero-length edges and zero-area triangles. */
static elastori_result elastori__rest_geometry(elastori_model *m, const elastori_model_desc *d, elastori_error *err) {
    elastori__r *x = m->z, cen[3] = {0, 0, 0}, p[3], lsum = 0;
    int i, e, t, nv = m->nv, ne = m->ne;
    for (i = 0; i < nv; ++i) { elastori__load_point(d, i, p); cen[0] += p[0]; cen[1] += p[1]; cen[2] += p[2]; }
    for (i = 0; i < 3; ++i) m->origin[i] = cen[i] / (elastori__r)nv;
    for (i = 0; i < nv; ++i) {
        elastori__load_point(d, i, p);
        x[3 * i] = p[0] - m->origin[0]; x[3 * i + 1] = p[1] - m->origin[1]; x[3 * i + 2] = p[2] - m->origin[2];
    }
    for (e = 0; e < ne; ++e) {
        elastori__r dv[3];
        elastori__sub(dv, x + 3 * m->edge_v[2 * e + 1], x + 3 * m->edge_v[2 * e]);
        m->l0[e] = elastori__norm3(dv);
        lsum += m->l0[e];
    }
    m->lbar = lsum / (elastori__r)ne;
    if (!(m->lbar > 0) || !elastori__finite(m->lbar))
        return elastori__fail(err, ELASTORI_ERROR_INVALID_MESH, "model: all edges have zero length");
    for (e = 0; e < ne; ++e) {
        if (!(m->l0[e] > 1e3 * ELASTORI__EPS * m->lbar))
            return elastori__fail(err, ELASTORI_ERROR_INVALID_MESH, "model: edge %d-%d has zero length (duplicated vertices?)",
                                  m->edge_v[2 * e], m->edge_v[2 * e + 1]);
        m->l0[e] /= m->lbar;
    }
    for (i = 0; i < 3 * nv; ++i) x[i] /= m->lbar;
    for (t = 0; t < m->nt; ++t) {
        elastori__r e1[3], e2[3], nn[3], l1, l2;
        elastori__sub(e1, x + 3 * m->tri[3 * t + 1], x + 3 * m->tri[3 * t]);
        elastori__sub(e2, x + 3 * m->tri[3 * t + 2], x + 3 * m->tri[3 * t]);
        elastori__cross(nn, e1, e2);
        l1 = elastori__dot(e1, e1); l2 = elastori__dot(e2, e2);
        if (!(elastori__norm3(nn) > 1e2 * ELASTORI__EPS * (l1 > l2 ? l1 : l2)))
            return elastori__fail(err, ELASTORI_ERROR_INVALID_MESH, "model: triangle %d (%d, %d, %d) has zero area", t, m->tri[3 * t],
                                  m->tri[3 * t + 1], m->tri[3 * t + 2]);
    }
    return ELASTORI_OK;
}

/* The state at creation: at rest where no rest angle was given, no supports, anchors or
   drags, zero force densities and moments. */
static void elastori__rest_state(elastori_model *m) {
    elastori__r ksum = 0;
    int e, i, kcount = 0, nv = m->nv;
    for (e = 0; e < m->ne; ++e) if (m->edge_kind[e] != ELASTORI_EDGE_BOUNDARY && m->edge_k[e] > 0) { ksum += m->edge_k[e]; kcount++; }
    m->kref = kcount ? ksum / (elastori__r)kcount : 1;
    for (i = 0; i < m->nh; ++i) {
        m->hinge[i].c = elastori__hinge_c_rest(m->z, m->hinge[i].v);
        m->rho[i] = elastori__fold_angle(m->z, m->hinge[i].v, 0);
        if (m->edge_rest[m->hinge[i].edge] == -1000) m->edge_rest[m->hinge[i].edge] = m->rho[i]; /* the start is at rest */
    }
    elastori__refresh_active(m);
    memset(m->support, 0, (size_t)nv);
    memset(m->dragged, 0, (size_t)nv);
    for (i = 0; i < nv; ++i) m->anchor_of[i] = -1;
    memset(m->z + 3 * nv, 0, (size_t)(m->n - 3 * nv) * sizeof(elastori__r));
    m->scale = 1;
    m->nsupports = 0; m->nanchors = 0;
    m->error[0] = 0;
}

/* Builds the model in the arena: the topology in scratch from its top, then the model's
   arrays, the rest geometry and state, the Jacobian's block pattern, the back-end's analysis
   and the solvers' workspace. */
static elastori_result elastori__build(const elastori_model_desc *d, elastori_model *m, elastori__arena *a, const elastori__counts *c,
                                       elastori_error *err) {
    elastori__topology tp;
    elastori_result res;
    int nrigid = 0;
    memset(&tp, 0, sizeof tp);
    tp.nv = d->vertex_count; tp.nt = (int)c->nt; tp.nhalf = (int)c->nhalf;
    res = elastori__find_edges(d, a, &tp, err);
    if (res == ELASTORI_OK) res = elastori__pair_halves(d, a, &tp, err);
    if (res != ELASTORI_OK) return res;
    {
        int *override = (int *)elastori__take_scratch(a, (size_t)tp.ne, sizeof(int));
        elastori_edge_kind *kind = (elastori_edge_kind *)elastori__take_scratch(a, (size_t)tp.ne, sizeof(elastori_edge_kind));
        if (a->overflow) return ELASTORI__TOO_SMALL(a, err);
        res = elastori__edge_kinds(d, a, &tp, kind, override, &nrigid, err);
        if (res != ELASTORI_OK) return res;
        elastori__layout(m, a, tp.nv, tp.ne, tp.nt, tp.nh, nrigid, elastori__max_anchors(d), d->solver);
        if (a->overflow) return ELASTORI__TOO_SMALL(a, err);
        m->nt = tp.nt; m->nh = tp.nh;
        elastori__fill_mesh(m, d, &tp, kind, override);
    }
    a->top = 0; /* the topology's scratch is given back */
    res = elastori__rest_geometry(m, d, err);
    if (res != ELASTORI_OK) return res;
    elastori__rest_state(m);
    m->workers = d->worker_count;
    m->enqueue_task = d->enqueue_task; m->finish_task = d->finish_task; m->task_user = d->user_task_context;
    res = elastori__build_blocks(m, a);
    m->vc_wanted = elastori__vchol_wanted(d);
    if (res == ELASTORI_OK && m->solver == ELASTORI_SOLVER_SPARSE) res = elastori__sparse_analyse(m, a);
    if (res == ELASTORI_ERROR_BUFFER_TOO_SMALL) return ELASTORI__TOO_SMALL(a, err);
    if (res != ELASTORI_OK)
        return elastori__fail(err, res, "model: the sparse factor would exceed 2^31 entries (the matrix-free back-end needs no factor)");
    m->fs_wanted = elastori__flat_start_wanted(d);
    elastori__layout_workspace(m, a);
    if (a->overflow) return ELASTORI__TOO_SMALL(a, err);
    if (m->cg.y) memset(m->cg.y, 0, (size_t)elastori__full_rows(m) * sizeof(elastori__r));
    m->cg.iterations_cap = 20000;
    return ELASTORI_OK;
}

static elastori_result elastori__init_in(const elastori_model_desc *desc, void *buffer, size_t bytes, elastori_model **out,
                                         elastori_error *err) {
    elastori__counts c;
    elastori__arena a;
    elastori_model *m;
    elastori_result res;
    if (!out) return elastori__fail(err, ELASTORI_ERROR_INVALID_ARGUMENT, "model_init: out is NULL");
    *out = NULL;
    res = elastori__check_desc(desc, &c, err);
    if (res != ELASTORI_OK) return res;
    if (!buffer || ((uintptr_t)buffer & 7u))
        return elastori__fail(err, ELASTORI_ERROR_INVALID_ARGUMENT, "model_init: buffer is NULL or not 8-byte aligned");
    memset(&a, 0, sizeof a);
    a.base = (unsigned char *)buffer; a.size = bytes;
    m = (elastori_model *)elastori__take(&a, 1, sizeof(elastori_model));
    if (!m)
        return elastori__fail(err, ELASTORI_ERROR_BUFFER_TOO_SMALL, "model_init: buffer of %lu bytes is too small", (unsigned long)bytes);
    memset(m, 0, sizeof *m);
    res = elastori__build(desc, m, &a, &c, err);
    if (res != ELASTORI_OK) return res;
    m->memory = a.peak;
    *out = m;
    return ELASTORI_OK;
}

/* The back-end the desc asks for, AUTO resolved (the same at sizing and at building). */
#define ELASTORI__AUTO_DENSE_VERTICES 6
static const elastori_model_desc *elastori__resolved_desc(const elastori_model_desc *desc, elastori_model_desc *copy) {
    if (!desc || desc->solver != ELASTORI_SOLVER_AUTO) return desc;
    *copy = *desc;
#ifdef ELASTORI_NO_MALLOC
    copy->solver = ELASTORI_SOLVER_CG;
#else
    copy->solver = desc->vertex_count <= ELASTORI__AUTO_DENSE_VERTICES ? ELASTORI_SOLVER_DENSE : ELASTORI_SOLVER_SPARSE;
#endif
    return copy;
}

ELASTORI_DEF elastori_result elastori_model_init(const elastori_model_desc *desc_in, void *buffer, size_t bytes, elastori_model **out,
                                                 elastori_error *err) {
    size_t need = 0;
    elastori_model_desc copy;
    const elastori_model_desc *desc = elastori__resolved_desc(desc_in, &copy);
    elastori_result res = elastori__init_in(desc, buffer, bytes, out, err);
    if (res == ELASTORI_ERROR_BUFFER_TOO_SMALL && elastori_model_size(desc, &need, NULL) == ELASTORI_OK)
        return elastori__fail(err, res, "model_init: buffer of %lu bytes is too small: elastori_model_size asks for %lu",
                              (unsigned long)bytes, (unsigned long)need);
    return res;
}

#ifndef ELASTORI_NO_MALLOC
static void *elastori__default_alloc(size_t bytes, void *user) { (void)user; return malloc(bytes); }
static void elastori__default_free(void *p, size_t bytes, void *user) { (void)user; (void)bytes; free(p); }
#else
/* no heap on this host: a NULL allocator fails cleanly */
static void *elastori__default_alloc(size_t bytes, void *user) { (void)user; (void)bytes; return NULL; }
static void elastori__default_free(void *p, size_t bytes, void *user) { (void)user; (void)bytes; (void)p; }
#endif

/* Builds the model with an allocator. The dense size bound always suffices; the sparse
   back-end's factor size is known only after its ordering, so a too-small first guess is
   doubled until the build fits. The model is then rebuilt in exactly the bytes it used. */
static elastori_result elastori__create_with(const elastori_model_desc *desc, const elastori_allocator *al, elastori_model **out,
                                             elastori_error *err) {
    size_t bound = 0, exact;
    void *buf, *buf2;
    elastori_model *m;
    elastori_result res;
    int tries;
    res = elastori__size_bound(desc, &bound, err);
    if (res != ELASTORI_OK) return res;
    for (tries = 0;; ++tries) {
        buf = al->alloc(bound, al->user);
        if (!buf)
            return elastori__fail(err, ELASTORI_ERROR_OUT_OF_MEMORY, "model_create: could not allocate %lu bytes", (unsigned long)bound);
        res = elastori__init_in(desc, buf, bound, &m, err);
        if (res == ELASTORI_OK) break;
        al->free(buf, bound, al->user);
        if (res != ELASTORI_ERROR_BUFFER_TOO_SMALL || desc->solver != ELASTORI_SOLVER_SPARSE || tries > 40 || bound > ((size_t)-1) / 4)
            return res;
        bound *= 2;
    }
    exact = m->memory;
    if (exact < bound / 8 * 7) {
        buf2 = al->alloc(exact, al->user);
        if (buf2) {
            elastori_model *m2;
            if (elastori__init_in(desc, buf2, exact, &m2, NULL) == ELASTORI_OK) {
                al->free(buf, bound, al->user);
                buf = buf2; bound = exact; m = m2;
            } else al->free(buf2, exact, al->user);
        }
    }
    m->owns_memory = 1;
    m->alloc = *al;
    m->memory = bound;
    *out = m;
    return ELASTORI_OK;
}

ELASTORI_DEF elastori_result elastori_model_create(const elastori_model_desc *desc, const elastori_allocator *alloc,
                                                   elastori_model **out, elastori_error *err) {
    elastori_allocator al;
    if (!out) return elastori__fail(err, ELASTORI_ERROR_INVALID_ARGUMENT, "model_create: out is NULL");
    *out = NULL;
    if (alloc) al = *alloc;
    else { al.alloc = elastori__default_alloc; al.free = elastori__default_free; al.user = NULL; }
    if (!al.alloc || !al.free) return elastori__fail(err, ELASTORI_ERROR_INVALID_ARGUMENT, "model_create: allocator without alloc/free");
    {
        elastori_model_desc copy;
        return elastori__create_with(elastori__resolved_desc(desc, &copy), &al, out, err);
    }
}

/* Dense: an upper bound computed from the mesh, no memory touched. Sparse: the fill of the
   factor depends on the ordering, so the model is built once with malloc and its size read. */
ELASTORI_DEF elastori_result elastori_model_size(const elastori_model_desc *desc_in, size_t *bytes, elastori_error *err) {
    elastori_allocator al;
    elastori_model *m = NULL;
    elastori_result res;
    elastori_model_desc copy;
    const elastori_model_desc *desc = elastori__resolved_desc(desc_in, &copy);
    if (!bytes) return elastori__fail(err, ELASTORI_ERROR_INVALID_ARGUMENT, "model_size: bytes is NULL");
    if (!desc || desc->solver != ELASTORI_SOLVER_SPARSE) return elastori__size_bound(desc, bytes, err);
    al.alloc = elastori__default_alloc; al.free = elastori__default_free; al.user = NULL;
    res = elastori__create_with(desc, &al, &m, err);
    if (res != ELASTORI_OK) return res;
    *bytes = m->memory;
    elastori_model_destroy(m);
    return ELASTORI_OK;
}

ELASTORI_DEF void elastori_model_destroy(elastori_model *m) {
    if (m && m->owns_memory) {
        elastori_allocator al = m->alloc;
        al.free(m, m->memory, al.user);
    }
}

ELASTORI_DEF size_t elastori_model_memory(const elastori_model *m) { return m ? m->memory : 0; }
ELASTORI_DEF elastori_solver elastori_model_solver(const elastori_model *m) {
    return m ? (elastori_solver)m->solver : ELASTORI_SOLVER_AUTO;
}
ELASTORI_DEF const char *elastori_model_error(const elastori_model *m) { return m ? m->error : "model is NULL"; }
ELASTORI_DEF int elastori_vertex_count(const elastori_model *m) { return m ? m->nv : 0; }
ELASTORI_DEF int elastori_edge_count(const elastori_model *m) { return m ? m->ne : 0; }
ELASTORI_DEF int elastori_triangle_count(const elastori_model *m) { return m ? m->nt : 0; }
ELASTORI_DEF int elastori_hinge_count(const elastori_model *m) { return m ? m->nh : 0; }
ELASTORI_DEF int elastori_active_hinge_count(const elastori_model *m) { return m ? m->nactive + m->nrigid : 0; }
ELASTORI_DEF int elastori_unknown_count(const elastori_model *m) { return m ? m->n : 0; }
ELASTORI_DEF int elastori_equation_count(const elastori_model *m) { return m ? elastori__rows(m) : 0; }
ELASTORI_DEF const int *elastori_triangles(const elastori_model *m) { return m ? m->tri : NULL; }

ELASTORI_DEF elastori_result elastori_edge_info(const elastori_model *m, int e, int *u, int *v, elastori_edge_kind *kind,
                                                elastori_real *k, elastori_real *rest) {
    if (!m || e < 0 || e >= m->ne) return ELASTORI_ERROR_INVALID_ARGUMENT;
    if (u) *u = m->edge_v[2 * e];
    if (v) *v = m->edge_v[2 * e + 1];
    if (kind) *kind = m->edge_kind[e];
    if (k) *k = m->edge_k[e];
    if (rest) *rest = m->edge_rest[e] * ELASTORI__DEG;
    return ELASTORI_OK;
}

ELASTORI_DEF int elastori_find_edge(const elastori_model *m, int u, int v) {
    int e;
    if (!m || u < 0 || v < 0 || u >= m->nv || v >= m->nv) return -1;
    for (e = m->vedge_start[u]; e < m->vedge_start[u + 1]; ++e) {
        int k = m->vedge[e], a = m->edge_v[2 * k], b = m->edge_v[2 * k + 1];
        if ((a == u && b == v) || (a == v && b == u)) return k;
    }
    return -1;
}

/* ---------------------------------------------------------------------------------------- */
/* Boundary conditions                                                                       */
/* ---------------------------------------------------------------------------------------- */

static int elastori__check_point(const elastori_real *p) {
    return p && elastori__finite(p[0]) && elastori__finite(p[1]) && elastori__finite(p[2]);
}
static void elastori__to_internal(const elastori_model *m, const elastori_real *p, elastori__r *q) {
    int i;
    for (i = 0; i < 3; ++i) q[i] = (p[i] - m->origin[i]) / m->lbar;
}

ELASTORI_DEF elastori_result elastori_set_support(elastori_model *m, int v, int on) {
    if (!m) return ELASTORI_ERROR_INVALID_ARGUMENT;
    if (v < 0 || v >= m->nv)
        return elastori__model_fail(m, ELASTORI_ERROR_INVALID_ARGUMENT, "set_support: vertex %d out of range [0, %d)", v, m->nv);
    if (!!on != !!m->support[v]) { m->nsupports += on ? 1 : -1; m->support[v] = (unsigned char)!!on; elastori__drop_kept_factor(m); }
    return ELASTORI_OK;
}
ELASTORI_DEF elastori_result elastori_clear_support(elastori_model *m, int v) { return elastori_set_support(m, v, 0); }
ELASTORI_DEF elastori_result elastori_set_fixed_pin(elastori_model *m, int v) {
    elastori_real p[3];
    int k;
    elastori_result res;
    if (!m) return ELASTORI_ERROR_INVALID_ARGUMENT;
    if (v < 0 || v >= m->nv)
        return elastori__model_fail(m, ELASTORI_ERROR_INVALID_ARGUMENT, "set_fixed_pin: vertex %d out of range [0, %d)", v, m->nv);
    for (k = 0; k < 3; ++k) p[k] = m->z[3 * v + k] * m->lbar + m->origin[k];
    res = elastori_set_anchor(m, v, p); /* first: it may fail (max_anchors), the support cannot */
    return res != ELASTORI_OK ? res : elastori_set_support(m, v, 1);
}

ELASTORI_DEF elastori_result elastori_clear_fixed_pin(elastori_model *m, int v) {
    elastori_result res = elastori_clear_anchor(m, v);
    return res != ELASTORI_OK ? res : elastori_clear_support(m, v);
}

ELASTORI_DEF int elastori_is_support(const elastori_model *m, int v) { return m && v >= 0 && v < m->nv && m->support[v]; }
ELASTORI_DEF int elastori_is_anchor(const elastori_model *m, int v) { return m && v >= 0 && v < m->nv && m->anchor_of[v] >= 0; }

ELASTORI_DEF elastori_result elastori_set_anchor(elastori_model *m, int v, const elastori_real p[3]) {
    int slot;
    if (!m) return ELASTORI_ERROR_INVALID_ARGUMENT;
    if (v < 0 || v >= m->nv)
        return elastori__model_fail(m, ELASTORI_ERROR_INVALID_ARGUMENT, "set_anchor: vertex %d out of range [0, %d)", v, m->nv);
    if (!p) return elastori__model_fail(m, ELASTORI_ERROR_INVALID_ARGUMENT, "set_anchor: position of vertex %d is NULL", v);
    if (!elastori__check_point(p))
        return elastori__model_fail(m, ELASTORI_ERROR_NON_FINITE, "set_anchor: position of vertex %d is not finite", v);
    slot = m->anchor_of[v];
    if (slot < 0) {
        /* anchors are kept sorted by vertex so that the rows have a fixed order */
        int i;
        if (m->nanchors >= m->max_anchors)
            return elastori__model_fail(m, ELASTORI_ERROR_CAPACITY,
                                        "set_anchor: vertex %d would be anchor %d; the model holds %d (desc.max_anchors)", v,
                                        m->nanchors + 1, m->max_anchors);
        for (i = m->nanchors; i > 0 && m->anchor_vertex[i - 1] > v; --i) {
            m->anchor_vertex[i] = m->anchor_vertex[i - 1];
            memcpy(m->anchor_p + 3 * i, m->anchor_p + 3 * (i - 1), 3 * sizeof(elastori__r));
            m->anchor_of[m->anchor_vertex[i]] = i;
        }
        slot = i;
        m->anchor_vertex[slot] = v; m->anchor_of[v] = slot; m->nanchors++;
        elastori__drop_kept_factor(m);
    }
    elastori__to_internal(m, p, m->anchor_p + 3 * slot);
    return ELASTORI_OK;
}

ELASTORI_DEF elastori_result elastori_clear_anchor(elastori_model *m, int v) {
    int i;
    if (!m) return ELASTORI_ERROR_INVALID_ARGUMENT;
    if (v < 0 || v >= m->nv)
        return elastori__model_fail(m, ELASTORI_ERROR_INVALID_ARGUMENT, "clear_anchor: vertex %d out of range [0, %d)", v, m->nv);
    if (m->anchor_of[v] < 0) return ELASTORI_OK;
    for (i = m->anchor_of[v]; i + 1 < m->nanchors; ++i) {
        m->anchor_vertex[i] = m->anchor_vertex[i + 1];
        memcpy(m->anchor_p + 3 * i, m->anchor_p + 3 * (i + 1), 3 * sizeof(elastori__r));
        m->anchor_of[m->anchor_vertex[i]] = i;
    }
    m->anchor_of[v] = -1; m->nanchors--;
    elastori__drop_kept_factor(m);
    return ELASTORI_OK;
}

ELASTORI_DEF elastori_result elastori_set_drag(elastori_model *m, int v, const elastori_real target[3]) {
    if (!m) return ELASTORI_ERROR_INVALID_ARGUMENT;
    if (v < 0 || v >= m->nv)
        return elastori__model_fail(m, ELASTORI_ERROR_INVALID_ARGUMENT, "set_drag: vertex %d out of range [0, %d)", v, m->nv);
    if (!target) return elastori__model_fail(m, ELASTORI_ERROR_INVALID_ARGUMENT, "set_drag: target of vertex %d is NULL", v);
    if (!elastori__check_point(target))
        return elastori__model_fail(m, ELASTORI_ERROR_NON_FINITE, "set_drag: target of vertex %d is not finite", v);
    elastori__to_internal(m, target, m->drag_p + 3 * v);
    m->dragged[v] = 1;
    return ELASTORI_OK;
}
ELASTORI_DEF elastori_result elastori_clear_drag(elastori_model *m, int v) {
    if (!m) return ELASTORI_ERROR_INVALID_ARGUMENT;
    if (v < 0 || v >= m->nv)
        return elastori__model_fail(m, ELASTORI_ERROR_INVALID_ARGUMENT, "clear_drag: vertex %d out of range [0, %d)", v, m->nv);
    m->dragged[v] = 0;
    return ELASTORI_OK;
}
ELASTORI_DEF void elastori_clear_drags(elastori_model *m) { if (m) memset(m->dragged, 0, (size_t)m->nv); }

ELASTORI_DEF elastori_result elastori_set_stiffness(elastori_model *m, int e, elastori_real k) {
    if (!m) return ELASTORI_ERROR_INVALID_ARGUMENT;
    if (e < 0 || e >= m->ne)
        return elastori__model_fail(m, ELASTORI_ERROR_INVALID_ARGUMENT, "set_stiffness: edge %d out of range [0, %d)", e, m->ne);
    if (!elastori__finite(k) || k < 0)
        return elastori__model_fail(m, ELASTORI_ERROR_INVALID_ARGUMENT, "set_stiffness: edge %d: stiffness must be finite and >= 0", e);
    if (m->edge_kind[e] == ELASTORI_EDGE_BOUNDARY)
        return elastori__model_fail(m, ELASTORI_ERROR_INVALID_ARGUMENT, "set_stiffness: edge %d is a boundary edge", e);
    if (k > 0 && !elastori__hinge_has_blocks(m, m->edge_hinge[e]))
        return elastori__model_fail(m, ELASTORI_ERROR_CAPACITY,
                                    "set_stiffness: edge %d was free when the sparse model was created, so its hinge has no place in the "
                                    "factor; create it with a positive stiffness",
                                    e);
    m->edge_k[e] = k;
    elastori__drop_kept_factor(m);
    elastori__refresh_active(m);
    return ELASTORI_OK;
}
ELASTORI_DEF elastori_result elastori_set_rest_angle(elastori_model *m, int e, elastori_real deg) {
    if (!m) return ELASTORI_ERROR_INVALID_ARGUMENT;
    if (e < 0 || e >= m->ne)
        return elastori__model_fail(m, ELASTORI_ERROR_INVALID_ARGUMENT, "set_rest_angle: edge %d out of range [0, %d)", e, m->ne);
    if (!elastori__finite(deg) || ELASTORI_FABS(deg) > 360)
        return elastori__model_fail(m, ELASTORI_ERROR_INVALID_ARGUMENT, "set_rest_angle: edge %d: angle must be finite, |angle| <= 360", e);
    if (m->edge_kind[e] == ELASTORI_EDGE_BOUNDARY)
        return elastori__model_fail(m, ELASTORI_ERROR_INVALID_ARGUMENT, "set_rest_angle: edge %d is a boundary edge", e);
    m->edge_rest[e] = deg / ELASTORI__DEG;
    return ELASTORI_OK;
}

/* ---------------------------------------------------------------------------------------- */
/* Hinge geometry: fold angle, its gradient and its exact Hessian                            */
/*   a = x[v0], b = x[v1] (the edge), c = x[v2] wing of triangle (a,b,c), d = x[v3] wing of  */
/*   (b,a,d). N1 = e x (c - a), N2 = (d - a) x e, e = b - a. Valley (both wings rising to the */
/*   normal side) is positive: rho = atan2((N2 x N1).e / |e|, N1.N2).                         */
/*   grad_c = l N1/|N1|^2, grad_d = l N2/|N2|^2, and with t_c = (c-a).e/l^2 (foot of c):       */
/*   grad_a = -(1-t_c) grad_c - (1-t_d) grad_d, grad_b = -t_c grad_c - t_d grad_d             */
/*   (paper eqs. 1-3: -cot(theta_v)/l = -(1-t)/h).                                            */
/* ---------------------------------------------------------------------------------------- */

static elastori__r elastori__wrap(elastori__r a) {
    while (a > ELASTORI__PI) a -= 2 * ELASTORI__PI;
    while (a <= -ELASTORI__PI) a += 2 * ELASTORI__PI;
    return a;
}

static elastori__r elastori__fold_angle(const elastori__r *x, const int *v, elastori__r ref) {
    const elastori__r *a = x + 3 * v[0], *b = x + 3 * v[1], *c = x + 3 * v[2], *d = x + 3 * v[3];
    elastori__r e[3], u[3], s[3], n1[3], n2[3], q[3], raw;
    elastori__sub(e, b, a); elastori__sub(u, c, a); elastori__sub(s, d, a);
    elastori__cross(n1, e, u); elastori__cross(n2, s, e);
    elastori__cross(q, n2, n1);
    raw = ELASTORI_ATAN2(elastori__dot(q, e) / elastori__norm3(e), elastori__dot(n1, n2));
    /* unwrap against the previous angle: folds may pass +-180 degrees without a jump */
    return ref + elastori__wrap(raw - ref);
}

static elastori__r elastori__hinge_c_rest(const elastori__r *x, const int *v) {
    const elastori__r *a = x + 3 * v[0], *b = x + 3 * v[1], *c = x + 3 * v[2], *d = x + 3 * v[3];
    elastori__r e[3], u[3], s[3], n1[3], n2[3], l, hc, hd;
    elastori__sub(e, b, a); elastori__sub(u, c, a); elastori__sub(s, d, a);
    elastori__cross(n1, e, u); elastori__cross(n2, s, e);
    l = elastori__norm3(e);
    hc = elastori__norm3(n1) / l; hd = elastori__norm3(n2) / l;
    /* l / hbar with 1/hbar = (1/hc + 1/hd) / 2 (paper eq. 4) */
    return l * (1 / hc + 1 / hd) / 2;
}

/* g[12]: gradient of rho over (a, b, c, d). H[144] (row-major, may be NULL): its Hessian. */
static void elastori__hinge_derivatives(const elastori__r *x, const int *v, elastori__r *g, elastori__r *H) {
    const elastori__r *a = x + 3 * v[0], *b = x + 3 * v[1], *c = x + 3 * v[2], *d = x + 3 * v[3];
    elastori__r e[3], u[3], s[3], n1[3], n2[3], l2, l, m1, m2, tc, td, gc[3], gd[3];
    int i, j;
    elastori__sub(e, b, a); elastori__sub(u, c, a); elastori__sub(s, d, a);
    elastori__cross(n1, e, u); elastori__cross(n2, s, e);
    l2 = elastori__dot(e, e); l = ELASTORI_SQRT(l2);
    m1 = elastori__dot(n1, n1); m2 = elastori__dot(n2, n2);
    tc = elastori__dot(u, e) / l2; td = elastori__dot(s, e) / l2;
    for (i = 0; i < 3; ++i) {
        gc[i] = l * n1[i] / m1; gd[i] = l * n2[i] / m2;
        g[i] = -(1 - tc) * gc[i] - (1 - td) * gd[i];
        g[3 + i] = -tc * gc[i] - td * gd[i];
        g[6 + i] = gc[i]; g[9 + i] = gd[i];
    }
    if (!H) return;
    {
        /* Jacobians over the 12 coordinates (a, b, c, d), each row of 12 */
        elastori__r JN1[3][12], JN2[3][12], Jl[12], Jtc[12], Jtd[12], Jgc[3][12], Jgd[3][12], Q1[3][3], Q2[3][3];
        memset(JN1, 0, sizeof JN1); memset(JN2, 0, sizeof JN2);
        memset(Jl, 0, sizeof Jl); memset(Jtc, 0, sizeof Jtc); memset(Jtd, 0, sizeof Jtd);
        /* [v]x w = v x w; column k of [v]x is v x e_k. dN1 = [u]x da - [e]x da - [u]x db + [e]x dc,
           dN2 = [e]x da - [s]x da + [s]x db - [e]x dd. */
        for (j = 0; j < 3; ++j) {
            elastori__r ek[3] = {0, 0, 0}, cu[3], ce[3], cs[3];
            ek[j] = 1;
            elastori__cross(cu, u, ek); elastori__cross(ce, e, ek); elastori__cross(cs, s, ek);
            for (i = 0; i < 3; ++i) {
                JN1[i][j] = cu[i] - ce[i]; JN1[i][3 + j] = -cu[i]; JN1[i][6 + j] = ce[i];
                JN2[i][j] = ce[i] - cs[i]; JN2[i][3 + j] = cs[i]; JN2[i][9 + j] = -ce[i];
            }
            Jl[j] = -e[j] / l; Jl[3 + j] = e[j] / l;
            Jtc[j] = (-e[j] - u[j] + 2 * tc * e[j]) / l2; Jtc[3 + j] = (u[j] - 2 * tc * e[j]) / l2; Jtc[6 + j] = e[j] / l2;
            Jtd[j] = (-e[j] - s[j] + 2 * td * e[j]) / l2; Jtd[3 + j] = (s[j] - 2 * td * e[j]) / l2; Jtd[9 + j] = e[j] / l2;
        }
        /* d(N/|N|^2) = (I - 2 n n^T) / |N|^2 dN */
        for (i = 0; i < 3; ++i)
            for (j = 0; j < 3; ++j) {
                Q1[i][j] = ((i == j ? 1 : 0) - 2 * n1[i] * n1[j] / m1) / m1;
                Q2[i][j] = ((i == j ? 1 : 0) - 2 * n2[i] * n2[j] / m2) / m2;
            }
        for (i = 0; i < 3; ++i)
            for (j = 0; j < 12; ++j) {
                elastori__r t1 = 0, t2 = 0;
                int k;
                for (k = 0; k < 3; ++k) { t1 += Q1[i][k] * JN1[k][j]; t2 += Q2[i][k] * JN2[k][j]; }
                Jgc[i][j] = n1[i] / m1 * Jl[j] + l * t1;
                Jgd[i][j] = n2[i] / m2 * Jl[j] + l * t2;
            }
        for (i = 0; i < 3; ++i)
            for (j = 0; j < 12; ++j) {
                H[i * 12 + j] = Jtc[j] * gc[i] - (1 - tc) * Jgc[i][j] + Jtd[j] * gd[i] - (1 - td) * Jgd[i][j];
                H[(3 + i) * 12 + j] = -Jtc[j] * gc[i] - tc * Jgc[i][j] - Jtd[j] * gd[i] - td * Jgd[i][j];
                H[(6 + i) * 12 + j] = Jgc[i][j];
                H[(9 + i) * 12 + j] = Jgd[i][j];
            }
    }
}

/* ---------------------------------------------------------------------------------------- */
/* Residual: equilibrium of non-support vertices (eq. 8), lengths (eq. 10), anchors, rigid    */
/* ---------------------------------------------------------------------------------------- */

/* The hinges' forces for hinges i0 .. i1 - 1 (of active, then rigid), added into F: M g, with
   M = -s k c (rho - rho0) for springs and mu for rigid hinges. */
static void elastori__hinge_forces(const elastori_model *m, const elastori__r *z, elastori__r scale, int i0, int i1, elastori__r *F,
                                   elastori__r *rho_out) {
    const elastori__r *x = z, *mu = z + 3 * m->nv + m->ne;
    int i, j, k;
    for (i = i0; i < i1; ++i) {
        int h = i < m->nactive ? m->active[i] : m->rigid[i - m->nactive];
        const elastori__hinge *hg = &m->hinge[h];
        elastori__r g[12], rho = elastori__fold_angle(x, hg->v, m->rho[h]), M;
        if (i < m->nactive) M = -scale * (m->edge_k[hg->edge] / m->kref) * hg->c * (rho - m->edge_rest[hg->edge]);
        else M = mu[i - m->nactive];
        if (rho_out) rho_out[h] = rho;
        elastori__hinge_derivatives(x, hg->v, g, NULL);
        for (j = 0; j < 4; ++j)
            for (k = 0; k < 3; ++k) F[3 * hg->v[j] + k] += M * g[3 * j + k];
    }
}

typedef struct elastori__forces_job {
    const elastori_model *m;
    const elastori__r *z;
    elastori__r scale, *F, *rho_out;
} elastori__forces_job;

static void elastori__run_tasks(const elastori_model *m, elastori_task_fn *task, int n, void *context);

/* Two workers' halves of the hinges, as in elastori__hinge_blocks_task: the second into F_part. */
static void elastori__hinge_forces_task(int begin, int end, int worker, void *context) {
    const elastori__forces_job *job = (const elastori__forces_job *)context;
    const elastori_model *m = job->m;
    int i, nh = m->nactive + m->nrigid;
    (void)worker;
    for (i = begin; i < end; ++i) {
        if (i == 0) { elastori__hinge_forces(m, job->z, job->scale, 0, nh / 2, job->F, job->rho_out); continue; }
        memset(m->F_part, 0, (size_t)3 * (size_t)m->nv * sizeof(elastori__r));
        elastori__hinge_forces(m, job->z, job->scale, nh / 2, nh, m->F_part, job->rho_out);
    }
}

/* Net internal force F_u of every vertex (3 nv), in internal units, from state z: the bars'
   w (x_v - x_u) and the hinges' (eq. 16). Also refreshes the tracked angles of the active
   hinges into rho_out (may alias m->rho). */
static void elastori__forces(const elastori_model *m, const elastori__r *z, elastori__r scale, elastori__r *F, elastori__r *rho_out) {
    const elastori__r *x = z, *w = z + 3 * m->nv;
    int e, k;
    memset(F, 0, (size_t)3 * (size_t)m->nv * sizeof(elastori__r));
    for (e = 0; e < m->ne; ++e) {
        int u = m->edge_v[2 * e], v = m->edge_v[2 * e + 1];
        elastori__r dv[3];
        elastori__sub(dv, x + 3 * v, x + 3 * u);
        for (k = 0; k < 3; ++k) { F[3 * u + k] += w[e] * dv[k]; F[3 * v + k] -= w[e] * dv[k]; }
    }
    if (m->F_part) { /* reserved with a split only: two workers */
        elastori__forces_job job;
        int i;
        job.m = m; job.z = z; job.scale = scale; job.F = F; job.rho_out = rho_out;
        elastori__run_tasks(m, elastori__hinge_forces_task, 2, &job);
        for (i = 0; i < 3 * m->nv; ++i) F[i] += m->F_part[i];
    } else {
        elastori__hinge_forces(m, z, scale, 0, m->nactive + m->nrigid, F, rho_out);
    }
}

/* Bending energy sum (k / kref) c (rho - rho0)^2 / 2 at state z (times kref: the caller's units). */
static elastori__r elastori__energy_at(const elastori_model *m, const elastori__r *z) {
    elastori__r E = 0;
    int i;
    for (i = 0; i < m->nactive; ++i) {
        const elastori__hinge *h = &m->hinge[m->active[i]];
        elastori__r d = elastori__fold_angle(z, h->v, m->rho[m->active[i]]) - m->edge_rest[h->edge];
        E += (m->edge_k[h->edge] / m->kref) * h->c * d * d / 2;
    }
    return E;
}

/* r (elastori__rows entries) at state z. F is scratch of 3 nv. */
static void elastori__residual_at(const elastori_model *m, const elastori__r *z, elastori__r *r, elastori__r *F) {
    const elastori__r *x = z;
    int v, e, row = 0, i;
    elastori__forces(m, z, m->scale, F, NULL);
    for (v = 0; v < m->nv; ++v)
        if (!m->support[v]) { r[row] = F[3 * v]; r[row + 1] = F[3 * v + 1]; r[row + 2] = F[3 * v + 2]; row += 3; }
    for (e = 0; e < m->ne; ++e) {
        elastori__r dv[3];
        elastori__sub(dv, x + 3 * m->edge_v[2 * e + 1], x + 3 * m->edge_v[2 * e]);
        /* (|d|^2 - l0^2) / (2 l0) written as (|d| - l0)(|d| + l0) / (2 l0) loses nothing near
           the solution. The 1 / l0 equilibrates the rows: every length row's gradient is a unit
           vector, so a short edge's row is not mistaken for rounding by the rank decisions and
           the regularization (it changes neither the constraint set nor the projection). */
        {
            elastori__r len = elastori__norm3(dv);
            r[row++] = (len - m->l0[e]) * (len + m->l0[e]) / (2 * m->l0[e]) - m->soft * z[3 * m->nv + e];
        }
    }
    for (i = 0; i < m->nanchors; ++i) {
        int u = m->anchor_vertex[i];
        r[row++] = x[3 * u] - m->anchor_p[3 * i];
        r[row++] = x[3 * u + 1] - m->anchor_p[3 * i + 1];
        r[row++] = x[3 * u + 2] - m->anchor_p[3 * i + 2];
    }
    for (i = 0; i < m->nrigid; ++i) {
        int h = m->rigid[i];
        r[row++] = elastori__fold_angle(x, m->hinge[h].v, m->rho[h]) - m->edge_rest[m->hinge[h].edge];
    }
}

/* ---------------------------------------------------------------------------------------- */
/* Jacobian C = dr/dz (eqs. 11-16 with the exact hinge Hessian), kept as local blocks that   */
/* every back-end reads: a 3x3 block d(F_u)/d(x_v) for each pair of vertices that share an   */
/* edge or a hinge, the edge vectors (x_v - x_u) (dF/dw, eq. 12; over l0 they are dL/dx,    */
/* eq. 13, of the equilibrated length rows), and the angle gradients of the rigid hinges     */
/* (dF/dmu and the rigid rows). d(F_v)/d(x_u) is the transpose of d(F_u)/d(x_v) (the        */
/* bending forces are an energy's gradient, the axial ones w (x_v - x_u)): one block is       */
/* stored per pair, for the lower-numbered vertex's rows.                                     */
/* The pattern is fixed for the model's life: supports and anchors only switch rows on/off.  */
/* ---------------------------------------------------------------------------------------- */

/* The dense back-end keeps blocks for every hinge, so any stiffness may change at run time;
   the sparse one only for the hinges that carry a moment at creation (k > 0 or rigid), since
   a free hinge's blocks would only add fill. */
static int elastori__hinge_in_pattern(const elastori_model *m, int h) {
    int e = m->hinge[h].edge;
    return m->solver == ELASTORI_SOLVER_DENSE || m->edge_kind[e] == ELASTORI_EDGE_RIGID || m->edge_k[e] > 0;
}

/* The neighbour entry of v in u's list (u itself first, then ascending: a binary search), or -1. */
static int elastori__block_index(const elastori_model *m, int u, int v) {
    int lo = m->nb_start[u] + 1, hi = m->nb_start[u + 1];
    if (v == u) return m->nb_start[u];
    while (lo < hi) {
        int mid = lo + (hi - lo) / 2;
        if (m->nb[mid] < v) lo = mid + 1; else hi = mid;
    }
    return lo < m->nb_start[u + 1] && m->nb[lo] == v ? lo : -1;
}

/* The stored block of the pair {u, v} (its rows are the lower-numbered vertex's). */
static int elastori__stored_block(const elastori_model *m, int u, int v) {
    int b = m->nb_blk[elastori__block_index(m, u, v)];
    return b >= 0 ? b : -1 - b;
}

/* The stored blocks (a,a), (b,b), (a,b) of edge a-b. */
static void elastori__edge_blocks(const elastori_model *m, int e, int *bk) {
    int p = m->edge_v[2 * e], q = m->edge_v[2 * e + 1];
    bk[0] = elastori__stored_block(m, p, p); bk[1] = elastori__stored_block(m, q, q); bk[2] = elastori__stored_block(m, p, q);
}

/* Whether hinge h's vertex pairs all have blocks (the pattern was made with it in). */
static int elastori__hinge_has_blocks(const elastori_model *m, int h) {
    const int *v = m->hinge[h].v;
    return m->hinge_blk ? m->hinge_blk[10 * h] >= 0 : elastori__block_index(m, v[2], v[3]) >= 0;
}

/* dL_e/dx_b = -dL_e/dx_a = (x_b - x_a) / l0 (eq. 13, the equilibrated length row of edge a-b) */
static void elastori__length_gradient(const elastori_model *m, int e, elastori__r *lv) {
    elastori__r il = 1 / m->l0[e];
    lv[0] = m->wvec[3 * e] * il; lv[1] = m->wvec[3 * e + 1] * il; lv[2] = m->wvec[3 * e + 2] * il;
}

/* Entry (k, l) of d(F_u)/d(x_v), v = nb[p] the p-th neighbour entry of u. */
static elastori__r elastori__block_entry(const elastori_model *m, int p, int k, int l) {
    int b = m->nb_blk[p];
    return b >= 0 ? m->xblk[9 * b + 3 * k + l] : m->xblk[9 * (-1 - b) + 3 * l + k];
}

static void elastori__sort_along(int *idx, int cnt, const elastori__r *pos, int axis);

/* Neighbour lists (self included), each entry's stored block, and (dense and sparse) the block
   tables of edges and hinges. Scratch, from the arena's top: vertex incidences, one mark per
   vertex. */
static elastori_result elastori__build_blocks(elastori_model *m, elastori__arena *a) {
    size_t top = a->top;
    int *mark = (int *)elastori__take_scratch(a, (size_t)m->nv, sizeof(int));
    int u, e, h, i, j, total = 0;
    if (a->overflow) return ELASTORI_ERROR_BUFFER_TOO_SMALL;
    /* neighbours of u: u, the ends of its edges, the four vertices of each hinge it is on. Two
       passes over vertex-incident lists built by counting. */
    {
        int *inc_start = (int *)elastori__take_scratch(a, (size_t)m->nv + 1, sizeof(int));
        int *inc = (int *)elastori__take_scratch(a, (size_t)4 * (size_t)m->nh + (size_t)2 * (size_t)m->ne + 1, sizeof(int));
        int *fill = (int *)elastori__take_scratch(a, (size_t)m->nv + 1, sizeof(int));
        if (a->overflow) return ELASTORI_ERROR_BUFFER_TOO_SMALL;
        /* incidence: entries >= 0 are hinges, < 0 are edges (-1 - e) */
        memset(inc_start, 0, ((size_t)m->nv + 1) * sizeof(int));
        for (e = 0; e < m->ne; ++e) { inc_start[m->edge_v[2 * e] + 1]++; inc_start[m->edge_v[2 * e + 1] + 1]++; }
        for (h = 0; h < m->nh; ++h) if (elastori__hinge_in_pattern(m, h)) for (i = 0; i < 4; ++i) inc_start[m->hinge[h].v[i] + 1]++;
        for (u = 0; u < m->nv; ++u) inc_start[u + 1] += inc_start[u];
        memcpy(fill, inc_start, ((size_t)m->nv + 1) * sizeof(int));
        for (e = 0; e < m->ne; ++e) { inc[fill[m->edge_v[2 * e]]++] = -1 - e; inc[fill[m->edge_v[2 * e + 1]]++] = -1 - e; }
        for (h = 0; h < m->nh; ++h) if (elastori__hinge_in_pattern(m, h)) for (i = 0; i < 4; ++i) inc[fill[m->hinge[h].v[i]]++] = h;
        for (u = 0; u < m->nv; ++u) mark[u] = -1;
        m->nb_start = (int *)elastori__take(a, (size_t)m->nv + 1, sizeof(int));
        if (a->overflow) return ELASTORI_ERROR_BUFFER_TOO_SMALL;
        for (u = 0; u < m->nv; ++u) {
            int c = 0, p;
            mark[u] = u; c++;
            for (p = inc_start[u]; p < inc_start[u + 1]; ++p) {
                int k = inc[p];
                if (k < 0) {
                    int other = m->edge_v[2 * (-1 - k)] == u ? m->edge_v[2 * (-1 - k) + 1] : m->edge_v[2 * (-1 - k)];
                    if (mark[other] != u) { mark[other] = u; c++; }
                } else
                    for (i = 0; i < 4; ++i) if (mark[m->hinge[k].v[i]] != u) { mark[m->hinge[k].v[i]] = u; c++; }
            }
            m->nb_start[u] = total;
            total += c;
        }
        m->nb_start[m->nv] = total;
        m->nnb = total;
        m->nb = (int *)elastori__take(a, (size_t)total, sizeof(int));
        if (a->overflow) return ELASTORI_ERROR_BUFFER_TOO_SMALL;
        for (u = 0; u < m->nv; ++u) mark[u] = -1;
        for (u = 0; u < m->nv; ++u) {
            int c = m->nb_start[u], p;
            mark[u] = u; m->nb[c++] = u;
            for (p = inc_start[u]; p < inc_start[u + 1]; ++p) {
                int k = inc[p];
                if (k < 0) {
                    int other = m->edge_v[2 * (-1 - k)] == u ? m->edge_v[2 * (-1 - k) + 1] : m->edge_v[2 * (-1 - k)];
                    if (mark[other] != u) { mark[other] = u; m->nb[c++] = other; }
                } else
                    for (i = 0; i < 4; ++i) if (mark[m->hinge[k].v[i]] != u) { mark[m->hinge[k].v[i]] = u; m->nb[c++] = m->hinge[k].v[i]; }
            }
            elastori__sort_along(m->nb + m->nb_start[u] + 1, c - m->nb_start[u] - 1, NULL, 0); /* for elastori__block_index */
        }
    }
    m->vedge_start = (int *)elastori__take(a, (size_t)m->nv + 1, sizeof(int));
    m->vedge = (int *)elastori__take(a, (size_t)2 * (size_t)m->ne, sizeof(int));
    if (a->overflow) return ELASTORI_ERROR_BUFFER_TOO_SMALL;
    memset(m->vedge_start, 0, ((size_t)m->nv + 1) * sizeof(int));
    for (e = 0; e < m->ne; ++e) { m->vedge_start[m->edge_v[2 * e] + 1]++; m->vedge_start[m->edge_v[2 * e + 1] + 1]++; }
    for (u = 0; u < m->nv; ++u) { m->vedge_start[u + 1] += m->vedge_start[u]; mark[u] = m->vedge_start[u]; }
    for (e = 0; e < m->ne; ++e) { m->vedge[mark[m->edge_v[2 * e]]++] = e; m->vedge[mark[m->edge_v[2 * e + 1]]++] = e; }
    /* one stored block per pair: u's own entry for v >= u, v's entry (transposed) for v < u */
    m->nb_blk = (int *)elastori__take(a, (size_t)total, sizeof(int));
    if (a->overflow) return ELASTORI_ERROR_BUFFER_TOO_SMALL;
    m->nblk = 0;
    for (u = 0; u < m->nv; ++u) {
        int p;
        for (p = m->nb_start[u]; p < m->nb_start[u + 1]; ++p)
            m->nb_blk[p] = m->nb[p] >= u ? m->nblk++ : -1 - m->nb_blk[elastori__block_index(m, m->nb[p], u)];
    }
    if (m->solver != ELASTORI_SOLVER_CG) {
        m->edge_blk = (int *)elastori__take(a, (size_t)3 * (size_t)m->ne, sizeof(int));
        m->hinge_blk = (int *)elastori__take(a, (size_t)10 * (size_t)m->nh, sizeof(int));
    }
    m->xblk = (elastori__r *)elastori__take(a, (size_t)9 * (size_t)m->nblk, sizeof(elastori__r));
    m->wvec = (elastori__r *)elastori__take(a, (size_t)3 * (size_t)m->ne, sizeof(elastori__r));
    m->gvec = (elastori__r *)elastori__take(a, (size_t)12 * (size_t)(m->nrigid > 0 ? m->nrigid : 1), sizeof(elastori__r));
    if (a->overflow) return ELASTORI_ERROR_BUFFER_TOO_SMALL;
    a->top = top;
    if (!m->hinge_blk) return ELASTORI_OK;
    for (e = 0; e < m->ne; ++e) elastori__edge_blocks(m, e, m->edge_blk + 3 * e);
    for (h = 0; h < m->nh; ++h) {
        int slot = 10 * h;
        for (i = 0; i < 4; ++i)
            for (j = i; j < 4; ++j, ++slot)
                m->hinge_blk[slot] = elastori__hinge_in_pattern(m, h) ? elastori__stored_block(m, m->hinge[h].v[i], m->hinge[h].v[j]) : -1;
    }
    return ELASTORI_OK;
}

static void elastori__shift_hessian(elastori_model *m);

/* Evaluates every block of C at state z. */
/* The hinges' terms of dF/dx for hinges i0 .. i1 - 1 (of active, then rigid), added into the
   blocks blk: F += M g, dF/dx = dM/dx g^T + M H; dM/dx = -s k c g for springs, dF/dmu = g. */
static void elastori__hinge_blocks(elastori_model *m, const elastori__r *z, int i0, int i1, elastori__r *blocks) {
    const elastori__r *x = z, *mu = z + 3 * m->nv + m->ne;
    int i, a, b, p, q, slot;
    for (i = i0; i < i1; ++i) {
        int h = i < m->nactive ? m->active[i] : m->rigid[i - m->nactive];
        const elastori__hinge *hg = &m->hinge[h];
        elastori__r g[12], H[144], rho = elastori__fold_angle(x, hg->v, m->rho[h]), M, dM;
        elastori__hinge_derivatives(x, hg->v, g, H);
        if (i < m->nactive) {
            dM = -m->scale * (m->edge_k[hg->edge] / m->kref) * hg->c;
            M = dM * (rho - m->edge_rest[hg->edge]);
        } else {
            dM = 0; M = mu[i - m->nactive];
            memcpy(m->gvec + 12 * (i - m->nactive), g, sizeof g);
        }
        for (a = 0, slot = 10 * h; a < 4; ++a)
            for (b = a; b < 4; ++b, ++slot) {
                /* rows of the lower-numbered vertex; (b, a) too if a wing meets itself */
                elastori__r *blk = blocks + 9 * (m->hinge_blk ? m->hinge_blk[slot] : elastori__stored_block(m, hg->v[a], hg->v[b]));
                int r = hg->v[a] <= hg->v[b] ? a : b, c = r == a ? b : a, twice = a != b && hg->v[a] == hg->v[b];
                for (p = 0; p < 3; ++p)
                    for (q = 0; q < 3; ++q) {
                        blk[3 * p + q] += dM * g[3 * r + p] * g[3 * c + q] + M * H[(3 * r + p) * 12 + 3 * c + q];
                        if (twice) blk[3 * p + q] += dM * g[3 * c + p] * g[3 * r + q] + M * H[(3 * c + p) * 12 + 3 * r + q];
                    }
            }
    }
}

typedef struct elastori__blocks_job {
    elastori_model *m;
    const elastori__r *z;
} elastori__blocks_job;

/* Two workers' halves of the hinges: the first into the blocks, the second into blocks of its
   own (xblk_part), added after both have run (so results differ from one worker's by rounding). */
static void elastori__hinge_blocks_task(int begin, int end, int worker, void *context) {
    const elastori__blocks_job *job = (const elastori__blocks_job *)context;
    elastori_model *m = job->m;
    int i, nh = m->nactive + m->nrigid;
    (void)worker;
    for (i = begin; i < end; ++i) {
        if (i == 0) { elastori__hinge_blocks(m, job->z, 0, nh / 2, m->xblk); continue; }
        memset(m->xblk_part, 0, (size_t)9 * (size_t)m->nblk * sizeof(elastori__r));
        elastori__hinge_blocks(m, job->z, nh / 2, nh, m->xblk_part);
    }
}

static void elastori__jacobian_blocks(elastori_model *m, const elastori__r *z) {
    const elastori__r *x = z, *w = z + 3 * m->nv;
    int e, k;
    memset(m->xblk, 0, (size_t)9 * (size_t)m->nblk * sizeof(elastori__r));
    /* axial terms: F_u += w (x_v - x_u), F_v -= w (x_v - x_u) (eq. 16) */
    for (e = 0; e < m->ne; ++e) {
        int look[3];
        const int *bk = m->edge_blk ? m->edge_blk + 3 * e : look;
        if (!m->edge_blk) elastori__edge_blocks(m, e, look);
        elastori__sub(m->wvec + 3 * e, x + 3 * m->edge_v[2 * e + 1], x + 3 * m->edge_v[2 * e]);
        for (k = 0; k < 3; ++k) {
            m->xblk[9 * bk[0] + 4 * k] -= w[e]; m->xblk[9 * bk[1] + 4 * k] -= w[e];
            m->xblk[9 * bk[2] + 4 * k] += w[e];
        }
    }
    if (m->xblk_part) { /* reserved with a split only: two workers */
        elastori__blocks_job job;
        size_t j, nb = (size_t)9 * (size_t)m->nblk;
        job.m = m; job.z = z;
        elastori__run_tasks(m, elastori__hinge_blocks_task, 2, &job);
        for (j = 0; j < nb; ++j) m->xblk[j] += m->xblk_part[j];
    } else {
        elastori__hinge_blocks(m, z, 0, m->nactive + m->nrigid, m->xblk);
    }
    if (m->prox != 0) elastori__shift_hessian(m);
}

/* Energy descent (elastori__descend): C with the Hessian block -dF/dx shifted by prox I on the
   vertices whose equilibrium is imposed, so that the Newton step solves the KKT system of
   min E + prox/2 |x - x_k|^2 under the constraints (a proximal, or Levenberg-Marquardt, step). */
static void elastori__shift_hessian(elastori_model *m) {
    int u, k;
    for (u = 0; u < m->nv; ++u) {
        elastori__r *blk;
        if (m->support[u]) continue;
        blk = m->xblk + 9 * m->nb_blk[m->nb_start[u]]; /* u's own block comes first and is stored */
        for (k = 0; k < 3; ++k) blk[4 * k] -= m->prox;
    }
}

/* Dense C^T (column j = row j of C, leading dimension n) from the blocks. */
static void elastori__dense_from_blocks(const elastori_model *m, elastori__r *CT, int *row_of) {
    int n = m->n, nrows = elastori__rows(m), u, e, i, k, p, row = 0;
    size_t ld = (size_t)n;
    memset(CT, 0, (size_t)n * (size_t)nrows * sizeof(elastori__r));
    for (u = 0; u < m->nv; ++u) {
        if (m->support[u]) continue;
        for (p = m->nb_start[u]; p < m->nb_start[u + 1]; ++p)
            for (k = 0; k < 3; ++k)
                for (i = 0; i < 3; ++i) CT[(size_t)(row + k) * ld + (size_t)(3 * m->nb[p] + i)] = elastori__block_entry(m, p, k, i);
        row += 3;
    }
    {
        int r = 0; /* row_of (scratch of nv): first equilibrium row of each vertex, or -1 */
        for (u = 0; u < m->nv; ++u) { row_of[u] = m->support[u] ? -1 : r; if (!m->support[u]) r += 3; }
        for (e = 0; e < m->ne; ++e) {
            int a = m->edge_v[2 * e], b = m->edge_v[2 * e + 1];
            const elastori__r *dv = m->wvec + 3 * e;
            elastori__r lv[3];
            elastori__length_gradient(m, e, lv);
            for (k = 0; k < 3; ++k) {
                if (row_of[a] >= 0) CT[(size_t)(row_of[a] + k) * ld + (size_t)(3 * m->nv + e)] = dv[k];
                if (row_of[b] >= 0) CT[(size_t)(row_of[b] + k) * ld + (size_t)(3 * m->nv + e)] = -dv[k];
                CT[(size_t)(row + e) * ld + (size_t)(3 * b + k)] = lv[k];  /* dL/dx_v = (x_v - x_u)^T / l0 */
                CT[(size_t)(row + e) * ld + (size_t)(3 * a + k)] = -lv[k];
            }
            CT[(size_t)(row + e) * ld + (size_t)(3 * m->nv + e)] = -m->soft;
        }
        row += m->ne;
        for (i = 0; i < m->nanchors; ++i)
            for (k = 0; k < 3; ++k, ++row) CT[(size_t)row * ld + (size_t)(3 * m->anchor_vertex[i] + k)] = 1;
        for (i = 0; i < m->nrigid; ++i, ++row) {
            const elastori__hinge *hg = &m->hinge[m->rigid[i]];
            const elastori__r *g = m->gvec + 12 * i;
            for (p = 0; p < 4; ++p)
                for (k = 0; k < 3; ++k) {
                    if (row_of[hg->v[p]] >= 0) CT[(size_t)(row_of[hg->v[p]] + k) * ld + (size_t)(3 * m->nv + m->ne + i)] += g[3 * p + k];
                    CT[(size_t)row * ld + (size_t)(3 * hg->v[p] + k)] += g[3 * p + k];
                }
        }
    }
    ELASTORI_ASSERT(row == nrows);
}

/* Matrix-free products in the full row numbering: rows are the equilibrium of every vertex
   (3 nv), the lengths (ne), the anchor row triples and the rigid hinges; rows of supports and
   of unused anchor triples are inactive (zero). y = C v, v = C^T y. The sparse back-end keeps a
   triple for every vertex (its pattern cannot change when an anchor is set); the matrix-free
   one a triple per anchor slot (max_anchors). */
static int elastori__anchor_triples(const elastori_model *m) { return m->solver == ELASTORI_SOLVER_CG ? m->max_anchors : m->nv; }
static int elastori__anchor_row(const elastori_model *m, int u) {
    return 3 * m->nv + m->ne + 3 * (m->solver == ELASTORI_SOLVER_CG ? m->anchor_of[u] : u);
}
static int elastori__rigid_row0(const elastori_model *m) { return 3 * m->nv + m->ne + 3 * elastori__anchor_triples(m); }
static int elastori__full_rows(const elastori_model *m) { return elastori__rigid_row0(m) + m->nrigid; }

static void elastori__apply_C(const elastori_model *m, const elastori__r *v, elastori__r *y) {
    int nv = m->nv, u, e, i, k, p, q;
    const elastori__r *vw = v + 3 * nv, *vmu = v + 3 * nv + m->ne;
    elastori__r *yeq = y, *ylen = y + 3 * nv, *yrig = y + elastori__rigid_row0(m);
    memset(y, 0, (size_t)elastori__full_rows(m) * sizeof(elastori__r));
    /* a vertex's sums in local variables: y aliases none of the inputs, but the compiler cannot
       assume that and would store and reload every partial sum */
    for (u = 0; u < nv; ++u) {
        elastori__r s0 = 0, s1 = 0, s2 = 0;
        if (m->support[u]) continue;
        for (p = m->nb_start[u]; p < m->nb_start[u + 1]; ++p) {
            int bk = m->nb_blk[p];
            const elastori__r *vx = v + 3 * m->nb[p], x0 = vx[0], x1 = vx[1], x2 = vx[2];
            if (bk >= 0) {
                const elastori__r *blk = m->xblk + 9 * bk;
                s0 += blk[0] * x0 + blk[1] * x1 + blk[2] * x2;
                s1 += blk[3] * x0 + blk[4] * x1 + blk[5] * x2;
                s2 += blk[6] * x0 + blk[7] * x1 + blk[8] * x2;
            } else {
                const elastori__r *blk = m->xblk + 9 * (-1 - bk);
                s0 += blk[0] * x0 + blk[3] * x1 + blk[6] * x2;
                s1 += blk[1] * x0 + blk[4] * x1 + blk[7] * x2;
                s2 += blk[2] * x0 + blk[5] * x1 + blk[8] * x2;
            }
        }
        yeq[3 * u] = s0; yeq[3 * u + 1] = s1; yeq[3 * u + 2] = s2;
    }
    for (e = 0; e < m->ne; ++e) {
        int a = m->edge_v[2 * e], b = m->edge_v[2 * e + 1];
        const elastori__r *dv = m->wvec + 3 * e, we = vw[e];
        elastori__r sl = 0;
        for (k = 0; k < 3; ++k) {
            if (!m->support[a]) yeq[3 * a + k] += dv[k] * we;
            if (!m->support[b]) yeq[3 * b + k] -= dv[k] * we;
            sl += dv[k] * (v[3 * b + k] - v[3 * a + k]);
        }
        ylen[e] = sl / m->l0[e] - m->soft * we; /* the length row's gradient is dv / l0 (elastori__length_gradient) */
    }
    for (u = 0; u < nv; ++u)
        if (m->anchor_of[u] >= 0) for (k = 0; k < 3; ++k) y[elastori__anchor_row(m, u) + k] = v[3 * u + k];
    for (i = 0; i < m->nrigid; ++i) {
        const elastori__hinge *hg = &m->hinge[m->rigid[i]];
        const elastori__r *g = m->gvec + 12 * i;
        for (q = 0; q < 4; ++q)
            for (k = 0; k < 3; ++k) {
                if (!m->support[hg->v[q]]) yeq[3 * hg->v[q] + k] += g[3 * q + k] * vmu[i];
                yrig[i] += g[3 * q + k] * v[3 * hg->v[q] + k];
            }
    }
}

static void elastori__apply_CT(const elastori_model *m, const elastori__r *y, elastori__r *v) {
    int nv = m->nv, u, e, i, k, p, q;
    const elastori__r *yeq = y, *ylen = y + 3 * nv, *yrig = y + elastori__rigid_row0(m);
    elastori__r *vw = v + 3 * nv, *vmu = v + 3 * nv + m->ne;
    memset(v, 0, (size_t)m->n * sizeof(elastori__r));
    for (u = 0; u < nv; ++u) {
        elastori__r y0, y1, y2;
        if (m->support[u]) continue;
        y0 = yeq[3 * u]; y1 = yeq[3 * u + 1]; y2 = yeq[3 * u + 2];
        for (p = m->nb_start[u]; p < m->nb_start[u + 1]; ++p) {
            int bk = m->nb_blk[p];
            elastori__r *vx = v + 3 * m->nb[p];
            if (bk >= 0) {
                const elastori__r *blk = m->xblk + 9 * bk;
                vx[0] += blk[0] * y0 + blk[3] * y1 + blk[6] * y2;
                vx[1] += blk[1] * y0 + blk[4] * y1 + blk[7] * y2;
                vx[2] += blk[2] * y0 + blk[5] * y1 + blk[8] * y2;
            } else {
                const elastori__r *blk = m->xblk + 9 * (-1 - bk);
                vx[0] += blk[0] * y0 + blk[1] * y1 + blk[2] * y2;
                vx[1] += blk[3] * y0 + blk[4] * y1 + blk[5] * y2;
                vx[2] += blk[6] * y0 + blk[7] * y1 + blk[8] * y2;
            }
        }
    }
    for (e = 0; e < m->ne; ++e) {
        int a = m->edge_v[2 * e], b = m->edge_v[2 * e + 1];
        const elastori__r *dv = m->wvec + 3 * e, yl = ylen[e] / m->l0[e]; /* dv / l0: the length row */
        elastori__r sw = 0;
        for (k = 0; k < 3; ++k) {
            if (!m->support[a]) sw += dv[k] * yeq[3 * a + k];
            if (!m->support[b]) sw -= dv[k] * yeq[3 * b + k];
            v[3 * b + k] += dv[k] * yl;
            v[3 * a + k] -= dv[k] * yl;
        }
        vw[e] = sw - m->soft * ylen[e];
    }
    for (u = 0; u < nv; ++u)
        if (m->anchor_of[u] >= 0) for (k = 0; k < 3; ++k) v[3 * u + k] += y[elastori__anchor_row(m, u) + k];
    for (i = 0; i < m->nrigid; ++i) {
        const elastori__hinge *hg = &m->hinge[m->rigid[i]];
        const elastori__r *g = m->gvec + 12 * i;
        for (q = 0; q < 4; ++q)
            for (k = 0; k < 3; ++k) {
                if (!m->support[hg->v[q]]) vmu[i] += g[3 * q + k] * yeq[3 * hg->v[q] + k];
                v[3 * hg->v[q] + k] += g[3 * q + k] * yrig[i];
            }
    }
}

/* Compact residual rows (elastori__rows order) to the full numbering. */
static void elastori__rows_to_full(const elastori_model *m, const elastori__r *r, elastori__r *y) {
    int u, i, k, row = 0, nv = m->nv;
    memset(y, 0, (size_t)elastori__full_rows(m) * sizeof(elastori__r));
    for (u = 0; u < nv; ++u) if (!m->support[u]) { for (k = 0; k < 3; ++k) y[3 * u + k] = r[row + k]; row += 3; }
    for (i = 0; i < m->ne; ++i) y[3 * nv + i] = r[row++];
    for (i = 0; i < m->nanchors; ++i) for (k = 0; k < 3; ++k) y[elastori__anchor_row(m, m->anchor_vertex[i]) + k] = r[row++];
    for (i = 0; i < m->nrigid; ++i) y[elastori__rigid_row0(m) + i] = r[row++];
}

/* ---------------------------------------------------------------------------------------- */
/* Dense back-end: complete orthogonal decomposition of C.                                    */
/*   C^T P = Q [R11 R12; 0 0] (Householder QR with column pivoting, rank r), then             */
/*   [R11 R12] = [T 0] Z (RZ step, as LAPACK's dtzrzf). C+ = Q [T^-T 0; 0 0] Z P^T.           */
/*   Reflectors of the QR live below the diagonal of CT's first r columns; those of Z in the  */
/*   R12 block (rows 0..r-1 of columns r..m-1).                                               */
/*   Two QRs, both blocked in panels of ELASTORI__QR_NB columns: without pivoting (level 3),  */
/*   kept when a condition estimate proves the pivoted one would keep the full rank (P = I,   */
/*   the common case away from singular states), and with column pivoting (dlaqps-style),     */
/*   which decides the rank otherwise. Kernels first, then the two QRs, then their use.       */
/* ---------------------------------------------------------------------------------------- */

/* x . y and y += alpha x over len entries, unrolled so that compilers vectorize them at -O2
   too (the two arrays never overlap: columns of one matrix). The dot product keeps sixteen
   partial sums in separate variables, so that the vector registers they become do not wait
   on each other's additions (four partial sums fill one register and run at the adder's
   latency: 1.3x slower with SSE2, 1.6x with AVX-512, measured at lengths 400-1700). */
static elastori__r elastori__dot_unrolled(int len, const elastori__r *ELASTORI__RESTRICT x, const elastori__r *ELASTORI__RESTRICT y) {
    elastori__r s0 = 0, s1 = 0, s2 = 0, s3 = 0, s4 = 0, s5 = 0, s6 = 0, s7 = 0;
    elastori__r t0 = 0, t1 = 0, t2 = 0, t3 = 0, t4 = 0, t5 = 0, t6 = 0, t7 = 0;
    int i = 0;
    for (; i + 16 <= len; i += 16) {
        s0 += x[i] * y[i]; s1 += x[i + 1] * y[i + 1]; s2 += x[i + 2] * y[i + 2]; s3 += x[i + 3] * y[i + 3];
        s4 += x[i + 4] * y[i + 4]; s5 += x[i + 5] * y[i + 5]; s6 += x[i + 6] * y[i + 6]; s7 += x[i + 7] * y[i + 7];
        t0 += x[i + 8] * y[i + 8]; t1 += x[i + 9] * y[i + 9]; t2 += x[i + 10] * y[i + 10]; t3 += x[i + 11] * y[i + 11];
        t4 += x[i + 12] * y[i + 12]; t5 += x[i + 13] * y[i + 13]; t6 += x[i + 14] * y[i + 14]; t7 += x[i + 15] * y[i + 15];
    }
    for (; i + 4 <= len; i += 4) { s0 += x[i] * y[i]; s1 += x[i + 1] * y[i + 1]; s2 += x[i + 2] * y[i + 2]; s3 += x[i + 3] * y[i + 3]; }
    for (; i < len; ++i) s0 += x[i] * y[i];
    if (len < 16) return (s0 + s1) + (s2 + s3); /* the same sum: the others are zero */
    return (((s0 + t0) + (s4 + t4)) + ((s1 + t1) + (s5 + t5))) + (((s2 + t2) + (s6 + t6)) + ((s3 + t3) + (s7 + t7)));
}
static void elastori__axpy_unrolled(int len, elastori__r alpha, const elastori__r *ELASTORI__RESTRICT x,
                                    elastori__r *ELASTORI__RESTRICT y) {
    int i = 0;
    for (; i + 4 <= len; i += 4) {
        y[i] += alpha * x[i];
        y[i + 1] += alpha * x[i + 1];
        y[i + 2] += alpha * x[i + 2];
        y[i + 3] += alpha * x[i + 3];
    }
    for (; i < len; ++i) y[i] += alpha * x[i];
}

/* y += a[0] x[0] + .. + a[3] x[3]: four axpys in one pass, y loaded and stored once (1.3x the
   speed of four passes with AVX-512, 1.9x with SSE2, measured at length 1700). */
static void elastori__axpy4_unrolled(int len, const elastori__r *a, const elastori__r *const *x, elastori__r *ELASTORI__RESTRICT y) {
    const elastori__r *ELASTORI__RESTRICT x0 = x[0], *ELASTORI__RESTRICT x1 = x[1], *ELASTORI__RESTRICT x2 = x[2],
                                          *ELASTORI__RESTRICT x3 = x[3];
    elastori__r a0 = a[0], a1 = a[1], a2 = a[2], a3 = a[3];
    int i = 0;
    for (; i + 2 <= len; i += 2) {
        y[i] += (a0 * x0[i] + a1 * x1[i]) + (a2 * x2[i] + a3 * x3[i]);
        y[i + 1] += (a0 * x0[i + 1] + a1 * x1[i + 1]) + (a2 * x2[i + 1] + a3 * x3[i + 1]);
    }
    for (; i < len; ++i) y[i] += (a0 * x0[i] + a1 * x1[i]) + (a2 * x2[i] + a3 * x3[i]);
}

/* y += sum a_k x_k over a stream of (a, x) of one length: batched four at a time. */
typedef struct elastori__axpy_batch {
    const elastori__r *x[4];
    elastori__r a[4];
    int n;
} elastori__axpy_batch;

static void elastori__batch_add(elastori__axpy_batch *bt, int len, elastori__r a, const elastori__r *x, elastori__r *y) {
    bt->x[bt->n] = x; bt->a[bt->n] = a;
    if (++bt->n == 4) { elastori__axpy4_unrolled(len, bt->a, bt->x, y); bt->n = 0; }
}

static void elastori__batch_flush(elastori__axpy_batch *bt, int len, elastori__r *y) {
    int k;
    for (k = 0; k < bt->n; ++k) elastori__axpy_unrolled(len, bt->a[k], bt->x[k], y);
    bt->n = 0;
}

/* Householder reflector for x[0..len): returns beta, stores v (v[0] = 1 implied) over x[1..],
   and tau; H = I - tau v v^T maps x to beta e1. */
static elastori__r elastori__householder(elastori__r *x, int len, int stride, elastori__r *tau) {
    elastori__r alpha = x[0], xnorm, beta;
    int i;
    {
        elastori__r tmp_scale = 0, ssq = 1;
        for (i = 1; i < len; ++i) {
            elastori__r aa = ELASTORI_FABS(x[(size_t)i * (size_t)stride]);
            if (aa == 0) continue;
            if (aa > tmp_scale) { ssq = 1 + ssq * (tmp_scale / aa) * (tmp_scale / aa); tmp_scale = aa; }
            else ssq += (aa / tmp_scale) * (aa / tmp_scale);
        }
        xnorm = tmp_scale * ELASTORI_SQRT(ssq);
    }
    if (xnorm == 0) { *tau = 0; return alpha; }
    beta = ELASTORI_SQRT(alpha * alpha + xnorm * xnorm);
    if (alpha > 0) beta = -beta;
    *tau = (beta - alpha) / beta;
    for (i = 1; i < len; ++i) x[(size_t)i * (size_t)stride] /= (alpha - beta);
    return beta;
}

/* Applies H = I - tau v v^T (v[0] = 1, v[1..len) at col[k+1..], contiguous) from the left to
   columns j0..j1-1 of the column-major block starting at row k. */
static void elastori__apply_left(elastori__r *A, size_t ld, int k, int len, elastori__r tau, const elastori__r *v, int j0, int j1,
                                 elastori__r *work) {
    if (tau == 0 || j1 <= j0) return;
#ifdef ELASTORI_USE_BLAS
    {
        int i;
        /* v with the implied 1: temporarily stored in work[0..len) */
        for (i = 0; i < len; ++i) work[i] = i ? v[i] : 1;
#ifdef ELASTORI_FLOAT
        cblas_sgemv(CblasColMajor, CblasTrans, len, j1 - j0, 1.0f, A + (size_t)j0 * ld + k, (int)ld, work, 1, 0.0f, work + len, 1);
        cblas_sger(CblasColMajor, len, j1 - j0, -tau, work, 1, work + len, 1, A + (size_t)j0 * ld + k, (int)ld);
#else
        cblas_dgemv(CblasColMajor, CblasTrans, len, j1 - j0, 1.0, A + (size_t)j0 * ld + k, (int)ld, work, 1, 0.0, work + len, 1);
        cblas_dger(CblasColMajor, len, j1 - j0, -tau, work, 1, work + len, 1, A + (size_t)j0 * ld + k, (int)ld);
#endif
    }
#else
    int j;
    (void)work;
    for (j = j0; j < j1; ++j) {
        elastori__r *col = A + (size_t)j * ld + k, s = col[0] + elastori__dot_unrolled(len - 1, v + 1, col + 1);
        s *= tau;
        col[0] -= s;
        elastori__axpy_unrolled(len - 1, -s, v + 1, col + 1);
    }
#endif
}

/* Small dense kernels of the pivoted QR (column-major; CBLAS when ELASTORI_USE_BLAS).
   y = alpha A^T x (A: rows x cols). */
static void elastori__gemv_t(int rows, int cols, elastori__r alpha, const elastori__r *A, size_t ld, const elastori__r *x, elastori__r *y) {
    int j;
    if (cols <= 0) return;
#ifdef ELASTORI_USE_BLAS
    if (rows > 0) {
#ifdef ELASTORI_FLOAT
        cblas_sgemv(CblasColMajor, CblasTrans, rows, cols, alpha, A, (int)ld, x, 1, 0.0f, y, 1);
#else
        cblas_dgemv(CblasColMajor, CblasTrans, rows, cols, alpha, A, (int)ld, x, 1, 0.0, y, 1);
#endif
        return;
    }
#endif
    for (j = 0; j < cols; ++j) y[j] = alpha * elastori__dot_unrolled(rows, A + (size_t)j * ld, x);
}

/* y += alpha A x, x and y with strides (A: rows x cols). */
static void elastori__gemv_n(int rows, int cols, elastori__r alpha, const elastori__r *A, size_t ld, const elastori__r *x, size_t incx,
                             elastori__r *y, size_t incy) {
    if (rows <= 0 || cols <= 0) return;
#ifdef ELASTORI_USE_BLAS
#ifdef ELASTORI_FLOAT
    cblas_sgemv(CblasColMajor, CblasNoTrans, rows, cols, alpha, A, (int)ld, x, (int)incx, 1.0f, y, (int)incy);
#else
    cblas_dgemv(CblasColMajor, CblasNoTrans, rows, cols, alpha, A, (int)ld, x, (int)incx, 1.0, y, (int)incy);
#endif
#else
    int i, j;
    for (j = 0; j < cols; ++j) {
        const elastori__r *a = A + (size_t)j * ld;
        elastori__r s = alpha * x[(size_t)j * incx];
        if (s == 0) continue;
        if (incy == 1) elastori__axpy_unrolled(rows, s, a, y);
        else for (i = 0; i < rows; ++i) y[(size_t)i * incy] += s * a[i];
    }
#endif
}

#ifdef ELASTORI__TILE
/* C(0:8, 0:4) += alpha sum_l X(0:8, l) Y(l, 0:4): the register tile of the level-3 updates.
   X(i, l) = X[i + l ldx] (eight contiguous rows per l), Y(l, j) = Y[l yl + j yj], C(i, j) =
   C[i ci + j cj]. The 32 sums are separate variables, which compilers keep in four to eight
   vector registers (a column's eight rows make one or two), so that each l loads eight
   entries of X and four of Y for 32 multiply-adds (the four-axpy pass: five loads and a store
   for four). Measured at 1600 x 1600 x 32 with AVX-512: 2.3x the four-axpy pass; with clang
   as fast as OpenBLAS's dgemm. */
static void elastori__tile_8x4(int k, elastori__r alpha, const elastori__r *ELASTORI__RESTRICT X, size_t ldx,
                               const elastori__r *ELASTORI__RESTRICT Y, size_t yl, size_t yj, elastori__r *ELASTORI__RESTRICT C, size_t ci,
                               size_t cj) {
    elastori__r t[32];
    elastori__r a0 = 0, a1 = 0, a2 = 0, a3 = 0, a4 = 0, a5 = 0, a6 = 0, a7 = 0;
    elastori__r b0 = 0, b1 = 0, b2 = 0, b3 = 0, b4 = 0, b5 = 0, b6 = 0, b7 = 0;
    elastori__r c0 = 0, c1 = 0, c2 = 0, c3 = 0, c4 = 0, c5 = 0, c6 = 0, c7 = 0;
    elastori__r d0 = 0, d1 = 0, d2 = 0, d3 = 0, d4 = 0, d5 = 0, d6 = 0, d7 = 0;
    int l, j;
    for (l = 0; l < k; ++l) {
        const elastori__r *x = X + (size_t)l * ldx, *y = Y + (size_t)l * yl;
        elastori__r y0 = y[0], y1 = y[yj], y2 = y[2 * yj], y3 = y[3 * yj];
        a0 += x[0] * y0;
        a1 += x[1] * y0;
        a2 += x[2] * y0;
        a3 += x[3] * y0;
        a4 += x[4] * y0;
        a5 += x[5] * y0;
        a6 += x[6] * y0;
        a7 += x[7] * y0;
        b0 += x[0] * y1;
        b1 += x[1] * y1;
        b2 += x[2] * y1;
        b3 += x[3] * y1;
        b4 += x[4] * y1;
        b5 += x[5] * y1;
        b6 += x[6] * y1;
        b7 += x[7] * y1;
        c0 += x[0] * y2;
        c1 += x[1] * y2;
        c2 += x[2] * y2;
        c3 += x[3] * y2;
        c4 += x[4] * y2;
        c5 += x[5] * y2;
        c6 += x[6] * y2;
        c7 += x[7] * y2;
        d0 += x[0] * y3;
        d1 += x[1] * y3;
        d2 += x[2] * y3;
        d3 += x[3] * y3;
        d4 += x[4] * y3;
        d5 += x[5] * y3;
        d6 += x[6] * y3;
        d7 += x[7] * y3;
    }
    /* through a contiguous copy: compilers vectorize from contiguous stores */
    t[0] = a0; t[1] = a1; t[2] = a2; t[3] = a3; t[4] = a4; t[5] = a5; t[6] = a6; t[7] = a7;
    t[8] = b0; t[9] = b1; t[10] = b2; t[11] = b3; t[12] = b4; t[13] = b5; t[14] = b6; t[15] = b7;
    t[16] = c0; t[17] = c1; t[18] = c2; t[19] = c3; t[20] = c4; t[21] = c5; t[22] = c6; t[23] = c7;
    t[24] = d0; t[25] = d1; t[26] = d2; t[27] = d3; t[28] = d4; t[29] = d5; t[30] = d6; t[31] = d7;
    for (j = 0; j < 4; ++j)
        for (l = 0; l < 8; ++l) C[(size_t)l * ci + (size_t)j * cj] += alpha * t[8 * j + l];
}

/* C += alpha X Y (C: rows x cols, sum over k) with the layouts of elastori__tile_8x4: tiles,
   and for the last rows % 8 and cols % 4 axpys down C's columns (contiguous ones) or sums. */
static void elastori__gemm_tiled(int rows, int cols, int k, elastori__r alpha, const elastori__r *X, size_t ldx, const elastori__r *Y,
                                 size_t yl, size_t yj, elastori__r *C, size_t ci, size_t cj) {
    int i, j, l, full_cols = cols - cols % 4, full_rows = rows - rows % 8;
    for (j = 0; j < full_cols; j += 4)
        for (i = 0; i < full_rows; i += 8)
            elastori__tile_8x4(k, alpha, X + i, ldx, Y + (size_t)j * yj, yl, yj, C + (size_t)i * ci + (size_t)j * cj, ci, cj);
    if (ci == 1)
        for (j = full_cols; j < cols; ++j) {
            elastori__axpy_batch bt;
            bt.n = 0;
            for (l = 0; l < k; ++l)
                elastori__batch_add(&bt, rows, alpha * Y[(size_t)l * yl + (size_t)j * yj], X + (size_t)l * ldx, C + (size_t)j * cj);
            elastori__batch_flush(&bt, rows, C + (size_t)j * cj);
        }
    for (j = 0; j < (ci == 1 ? full_cols : cols); ++j)
        for (i = j < full_cols ? full_rows : 0; i < rows; ++i) {
            elastori__r sum = 0;
            for (l = 0; l < k; ++l) sum += X[(size_t)i + (size_t)l * ldx] * Y[(size_t)l * yl + (size_t)j * yj];
            C[(size_t)i * ci + (size_t)j * cj] += alpha * sum;
        }
}

#endif

/* C += alpha X Y (C: rows x cols, leading dimension ldc; X: rows x k, leading dimension ldx;
   Y(l, j) = Y[l yl + j yj], one of yl and yj 1). */
static void elastori__gemm_add(int rows, int cols, int k, elastori__r alpha, const elastori__r *X, size_t ldx, const elastori__r *Y,
                               size_t yl, size_t yj, elastori__r *C, size_t ldc) {
    if (rows <= 0 || cols <= 0 || k <= 0) return;
#ifdef ELASTORI_USE_BLAS
#ifdef ELASTORI_FLOAT
#define ELASTORI__GEMM cblas_sgemm
#else
#define ELASTORI__GEMM cblas_dgemm
#endif
    if (yj == 1) ELASTORI__GEMM(CblasColMajor, CblasNoTrans, CblasTrans, rows, cols, k, alpha, X, (int)ldx, Y, (int)yl, 1, C, (int)ldc);
    else ELASTORI__GEMM(CblasColMajor, CblasNoTrans, CblasNoTrans, rows, cols, k, alpha, X, (int)ldx, Y, (int)yj, 1, C, (int)ldc);
#undef ELASTORI__GEMM
#elif defined(ELASTORI__TILE)
    elastori__gemm_tiled(rows, cols, k, alpha, X, ldx, Y, yl, yj, C, 1, ldc);
#else
    int j, l;
    for (j = 0; j < cols; ++j) {
        elastori__axpy_batch bt;
        bt.n = 0;
        for (l = 0; l < k; ++l) {
            elastori__r f = Y[(size_t)l * yl + (size_t)j * yj];
            if (f != 0) elastori__batch_add(&bt, rows, alpha * f, X + (size_t)l * ldx, C + (size_t)j * ldc);
        }
        elastori__batch_flush(&bt, rows, C + (size_t)j * ldc);
    }
#endif
}

/* W += A^T V (W: cols x k, A: rows x cols, V: rows x k). The tiled builds first pack V by rows
   into P (rows x k), so that a tile's eight entries of one row are contiguous. */
static void elastori__gemm_tn_add(int rows, int cols, int k, const elastori__r *A, size_t lda, const elastori__r *V, size_t ldv,
                                  elastori__r *W, size_t ldw, elastori__r *P) {
    if (rows <= 0 || cols <= 0 || k <= 0) return;
#ifdef ELASTORI_USE_BLAS
    (void)P;
#ifdef ELASTORI_FLOAT
    cblas_sgemm(CblasColMajor, CblasTrans, CblasNoTrans, cols, k, rows, 1.0f, A, (int)lda, V, (int)ldv, 1.0f, W, (int)ldw);
#else
    cblas_dgemm(CblasColMajor, CblasTrans, CblasNoTrans, cols, k, rows, 1.0, A, (int)lda, V, (int)ldv, 1.0, W, (int)ldw);
#endif
#elif defined(ELASTORI__TILE)
    {
        int r, i;
        for (r = 0; r < rows; ++r)
            for (i = 0; i < k; ++i) P[(size_t)r * (size_t)k + (size_t)i] = V[(size_t)i * ldv + (size_t)r];
        elastori__gemm_tiled(k, cols, rows, 1, P, (size_t)k, A, 1, lda, W, ldw, 1);
    }
#else
    int i, j;
    (void)P;
    for (i = 0; i < k; ++i)
        for (j = 0; j < cols; ++j) W[(size_t)i * ldw + (size_t)j] += elastori__dot_unrolled(rows, V + (size_t)i * ldv, A + (size_t)j * lda);
#endif
}

/* Householder QR with column pivoting of CT (n x mr) in place, blocked as LAPACK's dlaqps: in a
   panel of nb columns each reflector is applied at once only to the pivot column and to the
   pivot row (whose updated entries downdate the partial column norms exactly); the rest of the
   matrix is updated once per panel, A -= V F^T, with F = A^T V T accumulated column by column.
   A panel ends early when a norm lost too many digits to downdating (it is recomputed after the
   update). nb = 1 (no panel workspace: small models) is the textbook column-by-column QR.
   The rank ends at the first |R_kk| <= rank_tol |R_00|. It starts at column k_start, the
   columns before it factored already (their reflectors applied to the rest; qr.perm set), with
   r00 = |R_00| given; k_start = 0 factors all of CT. Returns the rank. */
static int elastori__qr_factor_from(elastori_model *m, int k_start, int mr, elastori__r rank_tol, elastori__r r00) {
    elastori__r *A = m->qr.CT, *vn1 = m->qr.norm, *vn2 = m->qr.norm0;
    const int nb = m->qr.blk ? ELASTORI__QR_NB : 1;
    elastori__r *F = m->qr.blk ? m->qr.blk + ELASTORI__QR_NB * ELASTORI__QR_NB : m->qr.work; /* mr x nb */
    elastori__r *aux = m->qr.blk ? m->qr.blk : m->qr.work + mr;                                /* nb + 1 */
    size_t ld = (size_t)m->n, ldf = (size_t)mr;
    int n = m->n, kmax = n < mr ? n : mr, j, k = k_start, rank = k_start, done = 0;
    for (j = k_start; j < mr; ++j) {
        if (k_start == 0) m->qr.perm[j] = j;
        vn1[j] = vn2[j] = elastori__vnorm(A + (size_t)j * ld + k_start, n - k_start);
    }
    while (k < kmax && !done) {
        int k0 = k, jb = 0, stale = 0, c;
        while (jb < nb && k0 + jb < kmax && !stale) {
            int kk = k0 + jb, p = kk, i;
            elastori__r *ck = A + (size_t)kk * ld, beta, tau;
            for (c = kk + 1; c < mr; ++c) if (vn1[c] > vn1[p]) p = c;
            if (p != kk) {
                elastori__r *cp = A + (size_t)p * ld, t;
                int ti;
                for (i = 0; i < n; ++i) { t = cp[i]; cp[i] = ck[i]; ck[i] = t; }
                for (i = 0; i < jb; ++i) {
                    t = F[(size_t)i * ldf + (size_t)p];
                    F[(size_t)i * ldf + (size_t)p] = F[(size_t)i * ldf + (size_t)kk];
                    F[(size_t)i * ldf + (size_t)kk] = t;
                }
                ti = m->qr.perm[p]; m->qr.perm[p] = m->qr.perm[kk]; m->qr.perm[kk] = ti;
                t = vn1[p]; vn1[p] = vn1[kk]; vn1[kk] = t;
                t = vn2[p]; vn2[p] = vn2[kk]; vn2[kk] = t;
            }
            /* the panel's earlier reflectors on the pivot column, rows kk..n-1 */
            elastori__gemv_n(n - kk, jb, -1, A + (size_t)k0 * ld + kk, ld, F + kk, ldf, ck + kk, 1);
            beta = elastori__householder(ck + kk, n - kk, 1, &m->qr.tau[kk]);
            tau = m->qr.tau[kk];
            if (kk == 0) r00 = ELASTORI_FABS(beta);
            if (!(ELASTORI_FABS(beta) > rank_tol * r00) || r00 == 0) { m->qr.tau[kk] = 0; done = 1; break; }
            ck[kk] = 1;
            /* F(:, jb) = tau A^T v - tau F(:, 0:jb) (V^T v), for the columns right of the pivot */
            for (c = k0; c <= kk; ++c) F[(size_t)jb * ldf + (size_t)c] = 0;
            elastori__gemv_t(n - kk, mr - kk - 1, tau, A + (size_t)(kk + 1) * ld + kk, ld, ck + kk,
                             F + (size_t)jb * ldf + (size_t)(kk + 1));
            if (jb > 0) {
                elastori__gemv_t(n - kk, jb, -tau, A + (size_t)k0 * ld + kk, ld, ck + kk, aux);
                elastori__gemv_n(mr - kk - 1, jb, 1, F + kk + 1, ldf, aux, 1, F + (size_t)jb * ldf + (size_t)(kk + 1), 1);
            }
            /* the pivot row, all the panel's reflectors: A(kk, c) -= F(c, 0:jb+1) V(kk, 0:jb+1)^T */
            for (i = 0; i < jb; ++i) aux[i] = A[(size_t)(k0 + i) * ld + (size_t)kk];
            aux[jb] = 1;
            elastori__gemv_n(mr - kk - 1, jb + 1, -1, F + kk + 1, ldf, aux, 1, A + (size_t)(kk + 1) * ld + kk, ld);
            ck[kk] = beta;
            rank = kk + 1;
            /* downdate the partial column norms with the updated pivot row */
            for (c = kk + 1; c < mr; ++c) {
                if (vn1[c] != 0) {
                    elastori__r t = ELASTORI_FABS(A[(size_t)c * ld + (size_t)kk]) / vn1[c], t2;
                    t = 1 - t * t; if (t < 0) t = 0;
                    t2 = t * (vn1[c] / vn2[c]) * (vn1[c] / vn2[c]);
                    if (t2 <= ELASTORI_SQRT(ELASTORI__EPS)) { vn2[c] = -1; stale = 1; } /* recompute after the update */
                    else vn1[c] *= ELASTORI_SQRT(t);
                }
            }
            jb++;
        }
        k = k0 + jb;
        if (done) break;
        /* the rest of the matrix: rows and columns from k, A -= V F^T */
        elastori__gemm_add(n - k, mr - k, jb, -1, A + (size_t)k0 * ld + k, ld, F + k, ldf, 1, A + (size_t)k * ld + k, ld);
        if (stale)
            for (c = k; c < mr; ++c)
                if (vn2[c] < 0) vn1[c] = vn2[c] = elastori__vnorm(A + (size_t)c * ld + k, n - k);
    }
    m->qr.rank = rank;
    m->qr.m = mr;
    m->qr.cod = 0;
    return rank;
}

static int elastori__qr_factor(elastori_model *m, int mr, elastori__r rank_tol) { return elastori__qr_factor_from(m, 0, mr, rank_tol, 0); }

/* Blocked Householder QR without pivoting, for the usual case of a well-conditioned C of full
   row rank: the same factors (P = I, rank mr) at level-3 speed. A panel of ELASTORI__QR_NB
   columns is factored column by column; its reflectors are gathered into the compact WY form
   H_0 .. H_{nb-1} = I - V T V^T (as LAPACK's dlarft) and the rest of the matrix is updated
   once per panel, A2 -= V T^T (V^T A2), so each trailing column is read once per panel instead
   of once per reflector. Whether the pivoted QR would have found a lower rank is decided
   afterwards from an estimate of cond(R) (see elastori__qr_accept_full_rank). */

/* T (kb x kb, upper, leading dimension ELASTORI__QR_NB) of the panel's reflectors, whose
   vectors start at A[(k0 + i) ld + k0 + i] with the unit diagonal implied. */
static void elastori__qr_form_t(const elastori__r *A, size_t ld, int n, int k0, int kb, const elastori__r *tau, elastori__r *T) {
    int i, l, r;
    for (i = 0; i < kb; ++i) {
        const elastori__r *vi = A + (size_t)(k0 + i) * ld;
        elastori__r *ti = T + (size_t)i * ELASTORI__QR_NB;
        for (l = 0; l < i; ++l) { /* t_l = -tau_i V(:, l)^T v_i */
            const elastori__r *vl = A + (size_t)(k0 + l) * ld;
            r = k0 + i + 1;
            ti[l] = -tau[k0 + i] * (vl[k0 + i] + elastori__dot_unrolled(n - r, vl + r, vi + r));
        }
        for (l = 0; l < i; ++l) { /* T(0:i, i) = T(0:i, 0:i) t */
            elastori__r s = 0;
            for (r = l; r < i; ++r) s += T[(size_t)r * ELASTORI__QR_NB + (size_t)l] * ti[r];
            ti[l] = s;
        }
        ti[i] = tau[k0 + i];
    }
}

/* W (m2 x kb) = W L, W T or W L^T in place, for a unit lower triangle L(p, i) = U[i ldu + p]
   (p > i; the diagonal and above are not read), a lower or an upper triangle T(p, i) =
   U[i ldu + p] (p >= i, p <= i). Columns are replaced in the order in which the ones they read
   are still unchanged. */
enum { ELASTORI__UNIT_LOWER, ELASTORI__LOWER, ELASTORI__UPPER, ELASTORI__UNIT_LOWER_T };
static void elastori__w_times_triangle(int m2, int kb, const elastori__r *U, size_t ldu, int kind, elastori__r *W, size_t w) {
#ifdef ELASTORI_USE_BLAS
    enum CBLAS_UPLO uplo = kind == ELASTORI__UPPER ? CblasUpper : CblasLower;
    enum CBLAS_TRANSPOSE tr = kind == ELASTORI__UNIT_LOWER_T ? CblasTrans : CblasNoTrans;
    enum CBLAS_DIAG diag = kind == ELASTORI__UPPER || kind == ELASTORI__LOWER ? CblasNonUnit : CblasUnit;
#ifdef ELASTORI_FLOAT
    cblas_strmm(CblasColMajor, CblasRight, uplo, tr, diag, m2, kb, 1.0f, U, (int)ldu, W, (int)w);
#else
    cblas_dtrmm(CblasColMajor, CblasRight, uplo, tr, diag, m2, kb, 1.0, U, (int)ldu, W, (int)w);
#endif
#else
    elastori__axpy_batch bt;
    int s, i, p, j;
    for (s = 0; s < kb; ++s) {
        elastori__r *wi;
        i = kind == ELASTORI__UNIT_LOWER || kind == ELASTORI__LOWER ? s : kb - 1 - s;
        wi = W + (size_t)i * w;
        bt.n = 0;
        if (kind == ELASTORI__UNIT_LOWER || kind == ELASTORI__LOWER) { /* column i gains columns p > i times L(p, i) */
            if (kind == ELASTORI__LOWER) {
                elastori__r tii = U[(size_t)i * ldu + (size_t)i];
                for (j = 0; j < m2; ++j) wi[j] *= tii;
            }
            for (p = i + 1; p < kb; ++p) elastori__batch_add(&bt, m2, U[(size_t)i * ldu + (size_t)p], W + (size_t)p * w, wi);
        } else if (kind == ELASTORI__UPPER) { /* column i from columns p <= i */
            elastori__r tii = U[(size_t)i * ldu + (size_t)i];
            for (j = 0; j < m2; ++j) wi[j] *= tii;
            for (p = 0; p < i; ++p) elastori__batch_add(&bt, m2, U[(size_t)i * ldu + (size_t)p], W + (size_t)p * w, wi);
        } else /* column i gains columns p < i times L(i, p) */
            for (p = 0; p < i; ++p) elastori__batch_add(&bt, m2, U[(size_t)p * ldu + (size_t)i], W + (size_t)p * w, wi);
        elastori__batch_flush(&bt, m2, wi);
    }
#endif
}

/* Columns j0..mr-1 of A (rows k0..n-1) times (I - V T V^T)^T, the panel's Q^T, with the
   panel's rows split into its unit lower triangle V1 (kb x kb) and the dense rest V2 below it,
   and the trailing columns' rows likewise into A2a (kb) and A2b:
   W = A2a^T V1 + A2b^T V2, W = W T, A2b -= V2 W^T, A2a -= (W V1^T)^T.
   W: m2 x kb (m2 = mr - j0 trailing columns); P: the packed V2 of elastori__gemm_tn_add. */
static void elastori__qr_update_trailing(elastori__r *A, size_t ld, int n, int k0, int kb, int j0, int mr, const elastori__r *T,
                                         elastori__r *W, elastori__r *P) {
    const elastori__r *V1 = A + (size_t)k0 * ld + k0, *V2 = V1 + kb;
    elastori__r *A2a = A + (size_t)j0 * ld + k0, *A2b = A2a + kb;
    int m2 = mr - j0, below = n - k0 - kb, i, j;
    size_t w = (size_t)m2;
    if (m2 <= 0) return;
    for (i = 0; i < kb; ++i)
        for (j = 0; j < m2; ++j) W[(size_t)i * w + (size_t)j] = A2a[(size_t)j * ld + (size_t)i];
    elastori__w_times_triangle(m2, kb, V1, ld, ELASTORI__UNIT_LOWER, W, w);
    elastori__gemm_tn_add(below, m2, kb, A2b, ld, V2, ld, W, w, P);
    elastori__w_times_triangle(m2, kb, T, ELASTORI__QR_NB, ELASTORI__UPPER, W, w);
    elastori__gemm_add(below, m2, kb, -1, V2, ld, W, w, 1, A2b, ld);
    elastori__w_times_triangle(m2, kb, V1, ld, ELASTORI__UNIT_LOWER_T, W, w);
    for (i = 0; i < kb; ++i)
        for (j = 0; j < m2; ++j) A2a[(size_t)j * ld + (size_t)i] -= W[(size_t)i * w + (size_t)j];
}

/* R y = x (transpose = 0) or R^T y = x, in place; R = the first mr columns' upper triangle. */
static void elastori__qr_solve_r(const elastori__r *A, size_t ld, int mr, elastori__r *x, int transpose) {
    int k, i;
    if (transpose)
        for (k = 0; k < mr; ++k) {
            const elastori__r *col = A + (size_t)k * ld;
            elastori__r s = x[k];
            for (i = 0; i < k; ++i) s -= col[i] * x[i];
            x[k] = s / col[k];
        }
    else
        for (k = mr - 1; k >= 0; --k) {
            const elastori__r *col = A + (size_t)k * ld;
            x[k] /= col[k];
            elastori__axpy_unrolled(k, -x[k], col, x);
        }
}

/* Estimate of |R^-1|_1 (Hager's method with Higham's extra test vector): a lower bound, as a
   rule within a small factor of the true norm, from a few triangular solves. x: 2 mr. */
static elastori__r elastori__qr_inverse_norm1(const elastori__r *A, size_t ld, int mr, elastori__r *x) {
    elastori__r *z = x + mr, est = 0, alt = 0;
    int it, i, j = -1; /* j: the unit vector e_j that x is (-1: the first, e / mr) */
    for (i = 0; i < mr; ++i) x[i] = (elastori__r)1 / (elastori__r)mr;
    for (it = 0; it < 5; ++it) {
        elastori__r s = 0, zx = 0, zmax = -1;
        int jnew = 0;
        elastori__qr_solve_r(A, ld, mr, x, 0); /* x = R^-1 x */
        for (i = 0; i < mr; ++i) s += ELASTORI_FABS(x[i]);
        if (it > 0 && !(s > est)) break;
        est = s;
        for (i = 0; i < mr; ++i) z[i] = x[i] >= 0 ? 1 : -1;
        elastori__qr_solve_r(A, ld, mr, z, 1); /* z = R^-T sign(x) */
        for (i = 0; i < mr; ++i) {
            if (ELASTORI_FABS(z[i]) > zmax) { zmax = ELASTORI_FABS(z[i]); jnew = i; }
            zx += z[i];
        }
        zx = j < 0 ? zx / (elastori__r)mr : z[j];
        if (zmax <= zx) break; /* no unit vector promises a larger |R^-1 e_j|_1 */
        j = jnew;
        for (i = 0; i < mr; ++i) x[i] = 0;
        x[j] = 1;
    }
    for (i = 0; i < mr; ++i) x[i] = (i % 2 ? -1 : 1) * (1 + (elastori__r)i / (elastori__r)(mr > 1 ? mr - 1 : 1));
    elastori__qr_solve_r(A, ld, mr, x, 0);
    for (i = 0; i < mr; ++i) alt += ELASTORI_FABS(x[i]);
    alt = 2 * alt / (3 * (elastori__r)mr);
    return alt > est ? alt : est;
}

/* The pivoted QR stops the rank at the first |R_kk| <= rank_tol |R_00|. With pivoting
   |R_kk| >= sigma_min(C) and |R_00| <= sigma_max(C) at every k, so it returns the full rank
   whenever cond_2(C) < 1 / rank_tol. Here cond_2 = |R|_2 |R^-1|_2 is bounded above by
   min(sqrt(mr) |R|_1, |R|_F) sqrt(mr) |R^-1|_1, with a factor 10 of margin because the
   estimate of |R^-1|_1 is a lower bound; below it the unpivoted factors are kept. */
static int elastori__qr_accept_full_rank(const elastori__r *A, size_t ld, int mr, elastori__r rank_tol, elastori__r *x) {
    elastori__r norm1 = 0, frob2 = 0, sq = ELASTORI_SQRT((elastori__r)mr), norm2, cond;
    int k, i;
    for (k = 0; k < mr; ++k) {
        const elastori__r *col = A + (size_t)k * ld;
        elastori__r s = 0;
        if (!(ELASTORI_FABS(col[k]) > 0)) return 0;
        for (i = 0; i <= k; ++i) { s += ELASTORI_FABS(col[i]); frob2 += col[i] * col[i]; }
        if (s > norm1) norm1 = s;
    }
    norm2 = sq * norm1 < ELASTORI_SQRT(frob2) ? sq * norm1 : ELASTORI_SQRT(frob2);
    cond = norm2 * sq * elastori__qr_inverse_norm1(A, ld, mr, x);
    return elastori__finite(cond) && 10 * cond * rank_tol < 1;
}

/* Applies this panel's reflectors k0..k1-1 (k1 - 1 first when undo) to column j of CT. */
static void elastori__qr_panel_to_column(elastori_model *m, int k0, int k1, int j, int undo) {
    size_t ld = (size_t)m->n;
    int s, k;
    for (s = k0; s < k1; ++s) {
        k = undo ? k1 - 1 - (s - k0) : s;
        elastori__apply_left(m->qr.CT, ld, k, m->n - k, m->qr.tau[k], m->qr.CT + (size_t)k * ld + k, j, j + 1, m->qr.work);
    }
}

/* Unpivoted blocked QR of CT (n x mr, mr <= n) with restricted pivoting. A column whose part
   on and below the diagonal has fallen to sqrt(rank_tol) times the largest column norm (the
   pivoted QR's |R_00|) once the earlier reflectors are applied is nearly dependent on the
   columns before it: it is moved behind the others (deferred: its reflectors of this panel
   undone, the last undeferred column brought in its place) and the factorization goes on
   without it, at level-3 speed. The deferred columns are trailing columns from then on; the
   pivoted QR then factors what is left of them (rows from the first deferred one), with the
   same rank rule |R_kk| <= rank_tol |R_00|. Near-dependent columns thus meet the pivoted QR's
   decision at the pivoted QR's cost for only them (herringbone_large: 225 of 1649 columns, its
   smallest kept |R_kk| 1.3e-3 |R_00|, the deferred ones below 1e-7). Returns the rank when
   cond(R11), the undeferred columns' triangle, accepts it; -1 when the pivoted QR must decide
   alone (CT is overwritten: the caller refills it). */
static int elastori__qr_factor_blocked(elastori_model *m, int mr, elastori__r rank_tol) {
    elastori__r *A = m->qr.CT, *T = m->qr.blk, *W = T + ELASTORI__QR_NB * ELASTORI__QR_NB;
    elastori__r *P = W + (size_t)ELASTORI__QR_NB * (size_t)m->m_max;
    elastori__r scale = 0, defer_tol = ELASTORI_SQRT(rank_tol);
    size_t ld = (size_t)m->n;
    int n = m->n, end = mr, k0, kb, k, j, i;
    for (j = 0; j < mr; ++j) {
        elastori__r nrm = elastori__vnorm(A + (size_t)j * ld, n);
        if (nrm > scale) scale = nrm;
        m->qr.perm[j] = j;
    }
    if (!(scale > 0) || !elastori__finite(scale)) return -1;
    for (k0 = 0; k0 < end; k0 += kb) {
        kb = end - k0 < ELASTORI__QR_NB ? end - k0 : ELASTORI__QR_NB;
        for (k = k0; k < k0 + kb;) {
            elastori__r *ck = A + (size_t)k * ld + k;
            elastori__r rest = ELASTORI_SQRT(elastori__dot_unrolled(n - k, ck, ck)), beta;
            if (!elastori__finite(rest) || rest == 0) rest = elastori__vnorm(ck, n - k); /* over- or underflow */
            if (!(rest > defer_tol * scale)) {
                elastori__qr_panel_to_column(m, k0, k, k, 1);
                if (k < --end) {
                    elastori__r *ce = A + (size_t)end * ld, *cc = A + (size_t)k * ld, t;
                    int ti = m->qr.perm[k];
                    for (i = 0; i < n; ++i) { t = ce[i]; ce[i] = cc[i]; cc[i] = t; }
                    m->qr.perm[k] = m->qr.perm[end]; m->qr.perm[end] = ti;
                    if (end >= k0 + kb) elastori__qr_panel_to_column(m, k0, k, k, 0); /* a panel column has them */
                }
                if (k0 + kb > end) kb = end - k0;
                continue;
            }
            beta = elastori__householder(ck, n - k, 1, &m->qr.tau[k]);
            elastori__apply_left(A, ld, k, n - k, m->qr.tau[k], ck, k + 1, k0 + kb, m->qr.work);
            ck[0] = beta;
            ++k;
        }
        if (kb > 0 && k0 + kb < mr) {
            elastori__qr_form_t(A, ld, n, k0, kb, m->qr.tau, T);
            elastori__qr_update_trailing(A, ld, n, k0, kb, k0 + kb, mr, T, W, P);
        }
    }
    if (end == 0 || !elastori__qr_accept_full_rank(A, ld, end, rank_tol, m->qr.work)) return -1;
    return elastori__qr_factor_from(m, end, mr, rank_tol, scale);
}

/* t = Q^T t (apply H_0 .. H_{r-1}) or t = Q t (reverse order). */
static void elastori__apply_q(const elastori_model *m, elastori__r *t, int transpose) {
    size_t ld = (size_t)m->n;
    int n = m->n, r = m->qr.rank, step, k;
    for (step = 0; step < r; ++step) {
        const elastori__r *v;
        elastori__r s, tau;
        k = transpose ? step : r - 1 - step;
        v = m->qr.CT + (size_t)k * ld + k;
        tau = m->qr.tau[k];
        if (tau == 0) continue;
        s = (t[k] + elastori__dot_unrolled(n - k - 1, v + 1, t + k + 1)) * tau;
        t[k] -= s;
        elastori__axpy_unrolled(n - k - 1, -s, v + 1, t + k + 1);
    }
}

/* Rows 0..k1-1 of the trapezoid times the block's H_{k1+kb-1} .. H_{k1} (see
   elastori__rz_factor): S = A(0:k1, K) + A(0:k1, r:m) V^T, S = S T, A(0:k1, K) -= S,
   A(0:k1, r:m) -= S V, where V (kb x (m - r)) is the block's rows of columns r..m-1. */
static void elastori__rz_block_above(elastori_model *m, int k1, int kb) {
    elastori__r *A = m->qr.CT, *T = m->qr.blk, *S = T + ELASTORI__QR_NB * ELASTORI__QR_NB;
    const elastori__r *AR = A + (size_t)m->qr.rank * (size_t)m->n, *V = AR + k1;
    size_t ld = (size_t)m->n, w = (size_t)k1;
    int nr = m->qr.m - m->qr.rank, i, j, p, l;
    /* T backwards, lower: T(i, i) = tau_i, T(i+1:, i) = -tau_i T(i+1:, i+1:) (V(i+1:, :) v_i) */
    for (i = kb - 1; i >= 0; --i) {
        elastori__r *ti = T + (size_t)i * ELASTORI__QR_NB, tau = m->qr.norm0[k1 + i];
        for (p = i + 1; p < kb; ++p) {
            elastori__r d = 0;
            for (l = 0; l < nr; ++l) d += V[(size_t)l * ld + (size_t)p] * V[(size_t)l * ld + (size_t)i];
            ti[p] = -tau * d;
        }
        for (p = kb - 1; p > i; --p) { /* ti(i+1:) = T(i+1:, i+1:) ti(i+1:), T lower: from the last row up */
            elastori__r sum = 0;
            for (j = i + 1; j <= p; ++j) sum += T[(size_t)j * ELASTORI__QR_NB + (size_t)p] * ti[j];
            ti[p] = sum;
        }
        ti[i] = tau;
    }
    for (j = 0; j < kb; ++j) memcpy(S + (size_t)j * w, A + (size_t)(k1 + j) * ld, w * sizeof(elastori__r));
    elastori__gemm_add(k1, kb, nr, 1, AR, ld, V, ld, 1, S, w);
    elastori__w_times_triangle(k1, kb, T, ELASTORI__QR_NB, ELASTORI__LOWER, S, w);
    for (j = 0; j < kb; ++j) {
        elastori__r *aj = A + (size_t)(k1 + j) * ld;
        const elastori__r *sj = S + (size_t)j * w;
        for (i = 0; i < k1; ++i) aj[i] -= sj[i];
    }
    elastori__gemm_add(k1, nr, kb, -1, S, w, V, 1, ld, A + (size_t)m->qr.rank * ld, ld);
}

/* RZ step on the r x m upper trapezoid: row k's reflector touches columns k and r..m-1. Its
   vector lives in row k of columns r..m-1; its tau in qr.norm0[k] (no longer needed). With
   the panel workspace the reflectors go in blocks of ELASTORI__QR_NB rows, from the last: each
   is applied at once to the rows of its block above it (column-wise: s = A(lo:k, k) +
   A(lo:k, r:m) v, then a rank-one update), and the block to all rows above it together, as
   LAPACK's dlarzb: A(0:k1, :) = A(0:k1, :) (I - U T U^T), U's columns u = e_k + v, T lower
   (the product H_k2 .. H_k1 backwards), in two products over the k1 x (m - r) block instead of
   two passes over it per reflector (herringbone_large, 222 dependent rows: 77 -> 37 ms). */
static void elastori__rz_factor(elastori_model *m) {
    elastori__r *A = m->qr.CT, *s = m->qr.work, *v = m->qr.work + m->qr.rank;
    size_t ld = (size_t)m->n;
    const int nb = m->qr.blk ? ELASTORI__QR_NB : 1;
    int r = m->qr.rank, mr = m->qr.m, k, k1, k2, i, j;
    if (r < mr) {
        for (k2 = r - 1; k2 >= 0; k2 = k1 - 1) {
            int lo = 0;
            k1 = k2 - nb + 1 < 0 ? 0 : k2 - nb + 1;
            if (nb > 1) lo = k1;
            for (k = k2; k >= k1; --k) {
                /* x = (A[k][k], A[k][r..mr)) */
                elastori__r alpha = A[(size_t)k * ld + (size_t)(k)], xnorm = 0, beta, tau, scale = 0, ssq = 1;
                elastori__r *ak = A + (size_t)k * ld;
                for (j = r; j < mr; ++j) {
                    elastori__r aa = ELASTORI_FABS(A[(size_t)j * ld + (size_t)(k)]);
                    if (aa == 0) continue;
                    if (aa > scale) { ssq = 1 + ssq * (scale / aa) * (scale / aa); scale = aa; }
                    else ssq += (aa / scale) * (aa / scale);
                }
                xnorm = scale * ELASTORI_SQRT(ssq);
                if (xnorm == 0) { m->qr.norm0[k] = 0; continue; }
                beta = ELASTORI_SQRT(alpha * alpha + xnorm * xnorm);
                if (alpha > 0) beta = -beta;
                tau = (beta - alpha) / beta;
                for (j = r; j < mr; ++j) v[j - r] = A[(size_t)j * ld + (size_t)(k)] /= (alpha - beta);
                ak[k] = beta;
                m->qr.norm0[k] = tau;
                if (k == lo) continue;
                /* rows lo..k-1 from the right: row_i -= tau (row_i . (1, v)) (1, v)^T */
                memcpy(s, ak + lo, (size_t)(k - lo) * sizeof(elastori__r));
                elastori__gemv_n(k - lo, mr - r, 1, A + (size_t)r * ld + lo, ld, v, 1, s, 1);
                for (i = 0; i < k - lo; ++i) ak[lo + i] -= tau * s[i];
                for (j = r; j < mr; ++j)
                    if (v[j - r] != 0) elastori__axpy_unrolled(k - lo, -tau * v[j - r], s, A + (size_t)j * ld + lo);
            }
            if (k1 > 0 && nb > 1) elastori__rz_block_above(m, k1, k2 - k1 + 1);
        }
    } else
        for (k = 0; k < r; ++k) m->qr.norm0[k] = 0;
    m->qr.cod = 1;
}

/* Projection d = (I - C+ C) d0 = Q (I - E_r) Q^T d0 with the current factors. */
static void elastori__dense_project(const elastori_model *m, const elastori__r *d0, elastori__r *d) {
    int i;
    if (d != d0) memcpy(d, d0, (size_t)m->n * sizeof(elastori__r));
    elastori__apply_q(m, d, 1);
    for (i = 0; i < m->qr.rank; ++i) d[i] = 0;
    elastori__apply_q(m, d, 0);
}

/* dz = -C+ rhs (minimum-norm least squares); rhs is overwritten with its rotation. Returns
   |rhs - C (-dz)| / |rhs|, the part of the residual no step can remove (0: consistent). */
static elastori__r elastori__dense_min_norm(elastori_model *m, elastori__r *rhs, elastori__r *dz) {
    elastori__r *A = m->qr.CT, *b = m->qr.work, rn, out2 = 0;
    size_t ld = (size_t)m->n;
    int r = m->qr.rank, mr = m->qr.m, i, k, j;
    if (!m->qr.cod) elastori__rz_factor(m);
    for (i = 0; i < mr; ++i) b[i] = rhs[m->qr.perm[i]];
    rn = elastori__vnorm(b, mr);
    /* b = Z b = H_0 (H_1 (... H_{r-1} b)) */
    for (k = r - 1; k >= 0; --k) {
        elastori__r tau = m->qr.norm0[k], s;
        if (tau == 0) continue;
        s = b[k];
        for (j = r; j < mr; ++j) s += A[(size_t)j * ld + (size_t)(k)] * b[j];
        s *= tau;
        b[k] -= s;
        for (j = r; j < mr; ++j) b[j] -= s * A[(size_t)j * ld + (size_t)(k)];
    }
    for (j = r; j < mr; ++j) out2 += b[j] * b[j];
    /* T^T y = b[0..r): T upper triangular in A[k][i] (row i, column k), i <= k */
    for (k = 0; k < r; ++k) {
        elastori__r s = b[k];
        for (i = 0; i < k; ++i) s -= A[(size_t)k * ld + (size_t)(i)] * dz[i];
        dz[k] = s / A[(size_t)k * ld + (size_t)(k)];
    }
    for (i = 0; i < r; ++i) dz[i] = -dz[i];
    for (i = r; i < m->n; ++i) dz[i] = 0;
    elastori__apply_q(m, dz, 0);
    return rn > 0 ? ELASTORI_SQRT(out2) / rn : 0;
}

static int elastori__dense_factor_at(elastori_model *m, const elastori__r *z, elastori__r rank_tol) {
    int rows = elastori__rows(m);
    elastori__jacobian_blocks(m, z);
    elastori__dense_from_blocks(m, m->qr.CT, m->qr.perm);
    if (m->qr.blk_skip > 0) m->qr.blk_skip--;
    else if (m->qr.blk && rows <= m->n && rows >= ELASTORI__QR_BLOCK_MIN) {
        int r = elastori__qr_factor_blocked(m, rows, rank_tol);
        if (r >= 0) return r;
        /* near a rank drop the pivoted QR decides, alone for the next few factorizations
           (neighbouring states are as ill-conditioned: a second QR each time would be waste) */
        m->qr.blk_skip = ELASTORI__QR_BLOCK_SKIP;
        elastori__dense_from_blocks(m, m->qr.CT, m->qr.perm);
    }
    return elastori__qr_factor(m, rows, rank_tol);
}

/* ---------------------------------------------------------------------------------------- */
/* Sparse back-end: LDL^T of the quasi-definite KKT matrix                                   */
/*   K = [ I  C^T ]   (unknowns: identity metric, as the dense back-end)                      */
/*       [ C  -eI ]   (rows: e = eps on active rows; inactive rows get -1 and no C entries)   */
/* Quasi-definite matrices have an LDL^T for every symmetric ordering (Vanderbei), so the     */
/* ordering is chosen once for fill alone: geometric nested dissection of the vertex, edge   */
/* and rigid-hinge groups by their rest positions. The numeric factorization is supernodal   */
/* and left-looking (a dense block column per supernode). Iterative refinement against eps = 0 */
/* removes the regularization's bias: the projection solves [I C^T; C 0][d; y] = [d0; 0], the */
/* Newton step [I C^T; C 0][dz; y] = [0; -r]; on an inconsistent r, dz tends to the          */
/* minimum-norm least-squares step (the regularized solution is (C^T C + eI)^-1 C^T r).      */
/* Variables, before ordering: x (3V), w (E), mu (R), equilibrium rows (3V), length rows (E), */
/* anchor rows (3V, one triple per vertex), rigid rows (R).                                  */
/* ---------------------------------------------------------------------------------------- */

typedef struct elastori__nd_ctx {
    const elastori__r *pos;          /* 3 per vertex */
    const int *adj_start, *adj;
    int *rank;                       /* per vertex: its place along the axis in the current part, -1 outside */
    int *cut_left, *cut_right;       /* per split position, see elastori__count_cuts */
    int *scratch;
    int *out, nout;
} elastori__nd_ctx;

static int elastori__before(const elastori__r *pos, int axis, int a, int b) {
    elastori__r pa, pb;
    if (!pos) return a < b;
    pa = pos[3 * a + axis]; pb = pos[3 * b + axis];
    return pa < pb || (pa == pb && a < b);
}

/* Heap sort of idx[0..cnt) by the coordinate along axis (ties by index: the order is the same
   on every platform), or by value when pos is NULL. In place and without recursion. */
static void elastori__sort_along(int *idx, int cnt, const elastori__r *pos, int axis) {
    int end, root, child, t, start;
    for (start = cnt / 2 - 1; start >= 0; --start)
        for (root = start; (child = 2 * root + 1) < cnt; root = child) {
            if (child + 1 < cnt && elastori__before(pos, axis, idx[child], idx[child + 1])) ++child;
            if (!elastori__before(pos, axis, idx[root], idx[child])) break;
            t = idx[root]; idx[root] = idx[child]; idx[child] = t;
        }
    for (end = cnt - 1; end > 0; --end) {
        t = idx[0]; idx[0] = idx[end]; idx[end] = t;
        for (root = 0; (child = 2 * root + 1) < end; root = child) {
            if (child + 1 < end && elastori__before(pos, axis, idx[child], idx[child + 1])) ++child;
            if (!elastori__before(pos, axis, idx[root], idx[child])) break;
            t = idx[root]; idx[root] = idx[child]; idx[child] = t;
        }
    }
}

/* idx sorted along an axis; a split at k puts idx[0..k) left. For every k, cut_left[k] counts
   the left vertices with a neighbour on the right and cut_right[k] the right vertices with a
   neighbour on the left: either set separates the two sides. A vertex at place r whose
   neighbours span places lo..hi is in the first for r < k <= hi and in the second for
   lo < k <= r, so one pass over the edges and a prefix sum give every k. */
static void elastori__count_cuts(elastori__nd_ctx *c, const int *idx, int cnt) {
    int r, p, *L = c->cut_left, *R = c->cut_right;
    for (r = 0; r <= cnt + 1; ++r) L[r] = R[r] = 0;
    for (r = 0; r < cnt; ++r) c->rank[idx[r]] = r;
    for (r = 0; r < cnt; ++r) {
        int g = idx[r], lo = r, hi = r;
        for (p = c->adj_start[g]; p < c->adj_start[g + 1]; ++p) {
            int q = c->rank[c->adj[p]];
            if (q < 0) continue;
            if (q < lo) lo = q;
            if (q > hi) hi = q;
        }
        if (hi > r) { L[r + 1]++; L[hi + 1]--; }
        if (lo < r) { R[lo + 1]++; R[r + 1]--; }
    }
    for (r = 1; r <= cnt; ++r) { L[r] += L[r - 1]; R[r] += R[r - 1]; }
}

/* Orders the vertices idx[0..cnt) for elimination: one part, the other part, then a separator
   (nested dissection). The split is searched over the two longest axes of the part's bounding
   box and over positions between 35% and 65% of the vertices, the separator taken from either
   side; it minimizes the separator's size over the share of the part that the smaller side
   gets, about the fill a separator causes per vertex it removes from the larger side. Against
   a split at the median of the longest axis, fill of the factor (Miura 32x32 / 64x64):
   943 k / 5.01 M -> 768 k / 4.00 M entries (METIS on the same vertex graph: 812 k / 4.19 M). */
static void elastori__nested_dissection(elastori__nd_ctx *c, int *idx, int cnt) {
    int i, k, a, axes[3] = {0, 1, 2}, best_axis = -1, best_k = 0, best_side = 0, na = 0, nb = 0, ns = 0, p;
    elastori__r lo[3], hi[3], best = 0;
    if (cnt <= 2) { for (i = 0; i < cnt; ++i) c->out[c->nout++] = idx[i]; return; }
    for (k = 0; k < 3; ++k) { lo[k] = hi[k] = c->pos[3 * idx[0] + k]; }
    for (i = 1; i < cnt; ++i)
        for (k = 0; k < 3; ++k) {
            elastori__r v = c->pos[3 * idx[i] + k];
            if (v < lo[k]) lo[k] = v;
            if (v > hi[k]) hi[k] = v;
        }
    for (i = 0; i < 3; ++i)
        for (k = i + 1; k < 3; ++k)
            if (hi[axes[k]] - lo[axes[k]] > hi[axes[i]] - lo[axes[i]]) { int t = axes[i]; axes[i] = axes[k]; axes[k] = t; }
    if (!(hi[axes[0]] - lo[axes[0]] > 0)) { for (i = 0; i < cnt; ++i) c->out[c->nout++] = idx[i]; return; }
    for (a = 0; a < 2 && hi[axes[a]] - lo[axes[a]] > 0; ++a) {
        int kmin = (int)(0.35 * cnt), kmax = (int)(0.65 * cnt), q;
        if (kmin < 1) kmin = 1;
        if (kmax < kmin) kmax = kmin;
        elastori__sort_along(idx, cnt, c->pos, axes[a]);
        elastori__count_cuts(c, idx, cnt);
        for (q = 0; q < 9; ++q) {
            int s;
            k = kmin + (kmax - kmin) * q / 8;
            for (s = 0; s < 2; ++s) {
                int sep = s == 0 ? c->cut_left[k] : c->cut_right[k];
                int left = k - (s == 0 ? sep : 0), right = cnt - k - (s == 1 ? sep : 0);
                elastori__r score = (elastori__r)sep / (elastori__r)(cnt - (left > right ? left : right));
                if (best_axis < 0 || score < best) { best = score; best_axis = a; best_k = k; best_side = s; }
            }
        }
        for (i = 0; i < cnt; ++i) c->rank[idx[i]] = -1;
    }
    if (best_axis != a - 1) elastori__sort_along(idx, cnt, c->pos, axes[best_axis]);
    for (i = 0; i < cnt; ++i) c->rank[idx[i]] = i;
    /* left part to the front of scratch, right part after it, separator at the back */
    for (i = 0; i < cnt; ++i) {
        int g = idx[i], left = i < best_k, in_sep = 0;
        if (left == (best_side == 0))
            for (p = c->adj_start[g]; p < c->adj_start[g + 1]; ++p) {
                int r = c->rank[c->adj[p]];
                if (r >= 0 && (r < best_k) != left) { in_sep = 1; break; }
            }
        if (in_sep) c->scratch[cnt - 1 - ns++] = g;
        else if (left) c->scratch[na++] = g;
    }
    for (i = best_k; i < cnt; ++i) {
        int g = idx[i], in_sep = 0;
        if (best_side == 1)
            for (p = c->adj_start[g]; p < c->adj_start[g + 1]; ++p) {
                int r = c->rank[c->adj[p]];
                if (r >= 0 && r < best_k) { in_sep = 1; break; }
            }
        if (!in_sep) c->scratch[na + nb++] = g;
    }
    ELASTORI_ASSERT(na + nb + ns == cnt);
    for (i = 0; i < cnt; ++i) { c->rank[idx[i]] = -1; idx[i] = c->scratch[i]; }
    elastori__nested_dissection(c, idx, na);
    elastori__nested_dissection(c, idx + na, nb);
    for (i = cnt - 1; i >= na + nb; --i) c->out[c->nout++] = idx[i];
}

/* Index of an unknown or row in the unpermuted KKT numbering. */
#define ELASTORI__VX(m, u, k) (3 * (u) + (k))
#define ELASTORI__VW(m, e) (3 * (m)->nv + (e))
#define ELASTORI__VMU(m, i) (3 * (m)->nv + (m)->ne + (i))
#define ELASTORI__VEQ(m, u, k) ((m)->n + 3 * (u) + (k))
#define ELASTORI__VLEN(m, e) ((m)->n + 3 * (m)->nv + (e))
#define ELASTORI__VANC(m, u, k) ((m)->n + 3 * (m)->nv + (m)->ne + 3 * (u) + (k))
#define ELASTORI__VRIG(m, i) ((m)->n + 6 * (m)->nv + (m)->ne + (i))

/* Calls f(ctx, row variable, column variable, slot) for every off-diagonal entry of the
   superset pattern of C, in the fixed order of the value maps. */
typedef void (*elastori__entry_fn)(void *ctx, int r, int c, int slot);
static void elastori__for_each_entry(const elastori_model *m, elastori__entry_fn f, void *ctx) {
    int u, p, k, l, e, i, q, slot = 0;
    for (u = 0; u < m->nv; ++u)
        for (p = m->nb_start[u]; p < m->nb_start[u + 1]; ++p)
            for (k = 0; k < 3; ++k)
                for (l = 0; l < 3; ++l) f(ctx, ELASTORI__VEQ(m, u, k), ELASTORI__VX(m, m->nb[p], l), slot++);
    for (e = 0; e < m->ne; ++e) {
        int a = m->edge_v[2 * e], b = m->edge_v[2 * e + 1];
        for (k = 0; k < 3; ++k) f(ctx, ELASTORI__VEQ(m, a, k), ELASTORI__VW(m, e), slot++);
        for (k = 0; k < 3; ++k) f(ctx, ELASTORI__VEQ(m, b, k), ELASTORI__VW(m, e), slot++);
        for (k = 0; k < 3; ++k) f(ctx, ELASTORI__VLEN(m, e), ELASTORI__VX(m, a, k), slot++);
        for (k = 0; k < 3; ++k) f(ctx, ELASTORI__VLEN(m, e), ELASTORI__VX(m, b, k), slot++);
        f(ctx, ELASTORI__VLEN(m, e), ELASTORI__VW(m, e), slot++); /* the soft bars' -1/kappa (elastori__descend) */
    }
    for (u = 0; u < m->nv; ++u)
        for (k = 0; k < 3; ++k) f(ctx, ELASTORI__VANC(m, u, k), ELASTORI__VX(m, u, k), slot++);
    for (i = 0; i < m->nrigid; ++i) {
        const int *hv = m->hinge[m->rigid[i]].v;
        for (q = 0; q < 4; ++q)
            for (k = 0; k < 3; ++k) f(ctx, ELASTORI__VEQ(m, hv[q], k), ELASTORI__VMU(m, i), slot++);
        for (q = 0; q < 4; ++q)
            for (k = 0; k < 3; ++k) f(ctx, ELASTORI__VRIG(m, i), ELASTORI__VX(m, hv[q], k), slot++);
    }
}

static int elastori__entry_count(const elastori_model *m) { return 9 * m->nnb + 13 * m->ne + 3 * m->nv + 24 * m->nrigid; }

typedef struct elastori__pattern_ctx {
    const int *pinv;
    int *count;     /* pass 1: entries per column; pass 2: next free position */
    int *Ki, *map;  /* pass 2 */
} elastori__pattern_ctx;

static void elastori__count_entry(void *ctx, int r, int c, int slot) {
    elastori__pattern_ctx *p = (elastori__pattern_ctx *)ctx;
    int a = p->pinv[r], b = p->pinv[c];
    (void)slot;
    p->count[a < b ? a : b]++;
}
static void elastori__place_entry(void *ctx, int r, int c, int slot) {
    elastori__pattern_ctx *p = (elastori__pattern_ctx *)ctx;
    int a = p->pinv[r], b = p->pinv[c], col = a < b ? a : b, pos = p->count[col]++;
    p->Ki[pos] = a > b ? a : b;
    p->map[slot] = pos;
}

/* Relaxed supernodes: column k joins the supernode of column k - 1 when it is k - 1's parent in
   the elimination tree (then k - 1's rows below k are among k's) and the zeros the merged block
   stores (k - 1's missing rows) stay a small share of it: up to 80% for blocks of at most 4
   columns, 10% up to 16, 5% beyond (shares as CHOLMOD's relaxed amalgamation uses). Zeros stay
   exact zeros in the factorization. Marks the first column of each supernode in start[]. */
static void elastori__mark_supernodes(const elastori__sparse *sp, int *start) {
    double actual = 0;
    int k, j0 = 0;
    for (k = 0; k < sp->N; ++k) {
        int join = 0;
        if (k > 0 && sp->parent[k - 1] == k) {
            double w = (double)(k - j0 + 1), stored = w * (w + 1) / 2 + w * (double)sp->Lnz[k],
                   zeros = stored - (actual + sp->Lnz[k] + 1);
            join = zeros <= (w <= 4 ? 0.8 : w <= 16 ? 0.1 : 0.05) * stored;
        }
        if (!join) { j0 = k; actual = 0; }
        start[k] = !join;
        actual += (double)sp->Lnz[k] + 1;
    }
}

/* The rows below each supernode (symbolic factorization): those of its columns in K and of
   its children's rows, below its last column. A child is a supernode whose first row lies in
   this one. Sorted, so that a descendant's rows that fall in one supernode's columns are
   contiguous. */
static elastori_result elastori__supernode_rows(elastori__sparse *sp) {
    int s, j, p, c, *flag = sp->relpos, *child = sp->head, *sibling = sp->next;
    for (j = 0; j < sp->N; ++j) flag[j] = -1;
    for (s = 0; s < sp->nsn; ++s) child[s] = -1;
    for (s = 0; s < sp->nsn; ++s) {
        int j1 = sp->sn[s + 1], ns = sp->snr[s + 1] - sp->snr[s], cnt = 0;
        int *S = sp->rows + sp->snr[s];
        for (j = sp->sn[s]; j < j1; ++j)
            for (p = sp->Kp[j] + 1; p < sp->Kp[j + 1]; ++p) {
                int r = sp->Ki[p];
                if (r < j1 || flag[r] == s) continue;
                if (cnt == ns) return ELASTORI_ERROR_INVALID_MESH; /* cannot happen: the counts bound it */
                flag[r] = s; S[cnt++] = r;
            }
        for (c = child[s]; c >= 0; c = sibling[c])
            for (p = sp->snr[c]; p < sp->snr[c + 1]; ++p) {
                int r = sp->rows[p];
                if (r < j1 || flag[r] == s) continue;
                if (cnt == ns) return ELASTORI_ERROR_INVALID_MESH;
                flag[r] = s; S[cnt++] = r;
            }
        if (cnt != ns) return ELASTORI_ERROR_INVALID_MESH;
        elastori__sort_along(S, cnt, NULL, 0);
        if (ns > 0) { int up = sp->sn_of[S[0]]; sibling[s] = child[up]; child[up] = s; }
    }
    return ELASTORI_OK;
}

/* Ordering, pattern of the permuted upper triangle, elimination tree and column counts, and
   the factor's storage. Everything is sized here, once. */
/* The sparse back-end's symbolic analysis, in the order its steps need each other. */

/* The elimination order (sp.perm, sp.pinv; and the energy Cholesky's analysis, which shares
   the vertex order): every anchor row, edge group (w_e, L_e) and rigid group (mu, rigid row)
   first: each touches only vertices that are already adjacent to each other, so eliminating it
   adds no fill beyond the vertex graph. Then the vertex groups (x_u, equilibrium of u) in
   geometric nested dissection of the vertex graph (two vertices are adjacent when they share
   an edge or a hinge in the pattern). */
static elastori_result elastori__sparse_order(elastori_model *m, elastori__arena *a) {
    int V = m->nv, E = m->ne, R = m->nrigid, N = m->sp.N, g, u, e, i, k, p;
    int *adj_start, *adj, *idx;
    elastori__r *pos;
    elastori__nd_ctx nd;
    adj_start = (int *)elastori__take_scratch(a, (size_t)V + 1, sizeof(int));
    idx = (int *)elastori__take_scratch(a, (size_t)V, sizeof(int));
    pos = (elastori__r *)elastori__take_scratch(a, (size_t)3 * (size_t)V, sizeof(elastori__r));
    nd.rank = (int *)elastori__take_scratch(a, (size_t)V, sizeof(int));
    nd.cut_left = (int *)elastori__take_scratch(a, (size_t)V + 2, sizeof(int));
    nd.cut_right = (int *)elastori__take_scratch(a, (size_t)V + 2, sizeof(int));
    nd.scratch = (int *)elastori__take_scratch(a, (size_t)V, sizeof(int));
    nd.out = (int *)elastori__take_scratch(a, (size_t)V, sizeof(int));
    if (a->overflow) return ELASTORI_ERROR_BUFFER_TOO_SMALL;
    for (u = 0; u <= V; ++u) adj_start[u] = m->nb_start[u] - u; /* the lists without self */
    adj = (int *)elastori__take_scratch(a, (size_t)adj_start[V] + 1, sizeof(int));
    if (a->overflow) return ELASTORI_ERROR_BUFFER_TOO_SMALL;
    for (u = 0; u < V; ++u) {
        int c = adj_start[u];
        for (p = m->nb_start[u]; p < m->nb_start[u + 1]; ++p) if (m->nb[p] != u) adj[c++] = m->nb[p];
    }
    memcpy(pos, m->z, (size_t)3 * (size_t)V * sizeof(elastori__r));
    for (u = 0; u < V; ++u) { idx[u] = u; nd.rank[u] = -1; }
    nd.pos = pos; nd.adj_start = adj_start; nd.adj = adj; nd.nout = 0;
    elastori__nested_dissection(&nd, idx, V);
    ELASTORI_ASSERT(nd.nout == V);
    if (m->vc_wanted && elastori__vchol_analyse(m, a, nd.out) != ELASTORI_OK)
        return a->overflow ? ELASTORI_ERROR_BUFFER_TOO_SMALL : ELASTORI_ERROR_INVALID_MESH;
    m->sp.perm = (int *)elastori__take(a, (size_t)N, sizeof(int));
    m->sp.pinv = (int *)elastori__take(a, (size_t)N, sizeof(int));
    if (a->overflow) return ELASTORI_ERROR_BUFFER_TOO_SMALL;
    k = 0;
    for (u = 0; u < V; ++u) for (i = 0; i < 3; ++i) m->sp.perm[k++] = ELASTORI__VANC(m, u, i);
    for (e = 0; e < E; ++e) { m->sp.perm[k++] = ELASTORI__VW(m, e); m->sp.perm[k++] = ELASTORI__VLEN(m, e); }
    for (i = 0; i < R; ++i) { m->sp.perm[k++] = ELASTORI__VMU(m, i); m->sp.perm[k++] = ELASTORI__VRIG(m, i); }
    for (g = 0; g < V; ++g) {
        u = nd.out[g];
        for (i = 0; i < 3; ++i) m->sp.perm[k++] = ELASTORI__VX(m, u, i);
        for (i = 0; i < 3; ++i) m->sp.perm[k++] = ELASTORI__VEQ(m, u, i);
    }
    ELASTORI_ASSERT(k == N);
    for (k = 0; k < N; ++k) m->sp.pinv[m->sp.perm[k]] = k;
    return ELASTORI_OK;
}

/* lower triangle of P K P^T, column-compressed (the order the factorization reads it in);
   the diagonal comes first in each column */
static elastori_result elastori__sparse_pattern(elastori_model *m, elastori__arena *a) {
    int N = m->sp.N, k, nent;
    elastori__pattern_ctx pc;
    nent = elastori__entry_count(m);
    m->sp.Kp = (int *)elastori__take(a, (size_t)N + 1, sizeof(int));
    m->sp.Ki = (int *)elastori__take(a, (size_t)nent + (size_t)N, sizeof(int));
    m->sp.Kx = (elastori__r *)elastori__take(a, (size_t)nent + (size_t)N, sizeof(elastori__r));
    m->sp.map = (int *)elastori__take(a, (size_t)nent, sizeof(int));
    if (a->overflow) return ELASTORI_ERROR_BUFFER_TOO_SMALL;
    {
        int *count = (int *)elastori__take_scratch(a, (size_t)N + 1, sizeof(int));
        if (a->overflow) return ELASTORI_ERROR_BUFFER_TOO_SMALL;
        for (k = 0; k <= N; ++k) count[k] = 0;
        pc.pinv = m->sp.pinv; pc.count = count + 1; pc.Ki = m->sp.Ki; pc.map = m->sp.map;
        elastori__for_each_entry(m, elastori__count_entry, &pc);
        m->sp.Kp[0] = 0;
        for (k = 0; k < N; ++k) m->sp.Kp[k + 1] = m->sp.Kp[k] + count[k + 1] + 1;
        for (k = 0; k < N; ++k) { m->sp.Ki[m->sp.Kp[k]] = k; count[k] = m->sp.Kp[k] + 1; }
        pc.count = count;
        elastori__for_each_entry(m, elastori__place_entry, &pc);
    }
    return ELASTORI_OK;
}

/* elimination tree and the number of entries in each column of L, from the upper triangle
   (column k's rows above k), transposed into scratch for the purpose */
static elastori_result elastori__sparse_etree(elastori__sparse *sp, elastori__arena *a) {
    int N = sp->N, k, p, *up, *ui;
    size_t top_upper;
    sp->parent = (int *)elastori__take(a, (size_t)N, sizeof(int));
    sp->Lnz = (int *)elastori__take(a, (size_t)N, sizeof(int));
    sp->relpos = (int *)elastori__take(a, (size_t)N, sizeof(int));
    sp->sn_of = (int *)elastori__take(a, (size_t)N, sizeof(int));
    top_upper = a->top;
    up = (int *)elastori__take_scratch(a, (size_t)N + 1, sizeof(int));
    ui = (int *)elastori__take_scratch(a, (size_t)sp->Kp[N], sizeof(int));
    if (a->overflow) return ELASTORI_ERROR_BUFFER_TOO_SMALL;
    {
        int *next = sp->relpos;
        for (k = 0; k <= N; ++k) up[k] = 0;
        for (k = 0; k < N; ++k) for (p = sp->Kp[k] + 1; p < sp->Kp[k + 1]; ++p) up[sp->Ki[p] + 1]++;
        for (k = 0; k < N; ++k) { up[k + 1] += up[k]; next[k] = up[k]; }
        for (k = 0; k < N; ++k)
            for (p = sp->Kp[k] + 1; p < sp->Kp[k + 1]; ++p) ui[next[sp->Ki[p]]++] = k;
    }
    {
        int *flag = sp->relpos;
        int total = 0;
        for (k = 0; k < N; ++k) {
            sp->parent[k] = -1; flag[k] = k; sp->Lnz[k] = 0;
            for (p = up[k]; p < up[k + 1]; ++p) {
                int r = ui[p];
                for (; flag[r] != k; r = sp->parent[r]) {
                    if (sp->parent[r] == -1) sp->parent[r] = k;
                    sp->Lnz[r]++;
                    flag[r] = k;
                }
            }
        }
        a->top = top_upper; /* the upper triangle is no longer needed */
        for (k = 0; k < N; ++k) {
            if (sp->Lnz[k] > 0x7fffffff - total) return ELASTORI_ERROR_INVALID_MESH; /* beyond int indices */
            total += sp->Lnz[k];
        }
        sp->nnzL = total;
        /* a factorization: sum over columns of Lnz^2 / 2 multiply-adds; a refinement step: about
           2 nnz(L) + 2 nnz(K). The factorization's dense kernels run about twice as fast per
           operation as the memory-bound solves (measured: Miura 16x16 / 32x32 / 64x64, 1.8 / 14 /
           100 ms a factorization against 0.07 / 0.31 / 4.7 ms a solve). */
        {
            double fl = 0;
            for (k = 0; k < N; ++k) fl += 0.5 * (double)sp->Lnz[k] * (double)sp->Lnz[k];
            sp->refresh_cost = (elastori__r)(fl / (2.0 * ((double)total + (double)sp->Kp[N]) + 1.0) / 2.0);
            if (sp->refresh_cost < 1) sp->refresh_cost = 1;
        }
    }
    return ELASTORI_OK;
}

/* The split for two workers. Above some node, the supernodal elimination tree is a chain of
   single children (its roots, a forest's, are the children of a virtual root); the node and
   that chain are the top (the last supernodes: every other one descends from the node), and
   the node's children's subtrees are shared out between two bins, the largest first into the
   lighter (entries of L), each subtree whole: the bins are independent of each other until the
   top. No split (serial) with one worker, or when one bin would hold less than a tenth. Each bin
   gets its own scratch: work[1] beside the sparse struct's own arrays, which are work[0]. */
#define ELASTORI__SPLIT_MIN_ENTRIES 400000 /* smaller factors are not split: the hand-over costs more than the work shared */
static elastori_result elastori__sparse_split(elastori_model *m, elastori__arena *a, int most, int widest) {
    const int nsn = m->sp.nsn;
    size_t top = a->top;
    int *sparent, *kids, s, node = -1, nkids, last = -1, i;
    double *cost, load[2] = {0, 0}, total;
    elastori__sp_work *w1 = &m->sp.work[1];
    m->sp.split = 0;
    if (m->workers < 2 || nsn < 3 || m->sp.nnzL < ELASTORI__SPLIT_MIN_ENTRIES) return ELASTORI_OK;
    m->sp.bin = (unsigned char *)elastori__take(a, (size_t)nsn, 1);
    sparent = (int *)elastori__take_scratch(a, (size_t)nsn, sizeof(int));
    kids = (int *)elastori__take_scratch(a, (size_t)nsn, sizeof(int));
    cost = (double *)elastori__take_scratch(a, (size_t)nsn, sizeof(double));
    if (a->overflow) return ELASTORI_ERROR_BUFFER_TOO_SMALL;
    for (s = 0; s < nsn; ++s) {
        int p = m->sp.parent[m->sp.sn[s + 1] - 1];
        sparent[s] = p < 0 ? -1 : m->sp.sn_of[p];
        cost[s] = (double)(m->sp.snx[s + 1] - m->sp.snx[s]);
    }
    for (s = 0; s < nsn; ++s) if (sparent[s] >= 0) cost[sparent[s]] += cost[s]; /* parents come later: subtree sums */
    for (;;) { /* down the chain of single children */
        for (s = 0, nkids = 0; s < nsn; ++s) if (sparent[s] == node) { kids[nkids++] = s; last = s; }
        if (nkids != 1) break;
        node = last;
    }
    if (nkids < 2) { a->top = top; return ELASTORI_OK; }
    m->sp.top = node < 0 ? nsn : node;
    for (s = 0; s < nsn; ++s) m->sp.bin[s] = 2; /* 2: the top */
    for (i = 0, total = 0; i < nkids; ++i) total += cost[kids[i]];
    for (i = 0; i < nkids; ++i) { /* in the order of the children: the bins' columns in long runs (no cache line shared) */
        int b = load[0] + cost[kids[i]] / 2 > total / 2;
        m->sp.bin[kids[i]] = (unsigned char)b;
        load[b] += cost[kids[i]];
    }
    for (s = m->sp.top - 1; s >= 0; --s) if (m->sp.bin[s] == 2) m->sp.bin[s] = m->sp.bin[sparent[s]];
    a->top = top;
    if (load[0] < 0.1 * (load[0] + load[1]) || load[1] < 0.1 * (load[0] + load[1])) return ELASTORI_OK;
    m->sp.top_col = m->sp.top < nsn ? m->sp.sn[m->sp.top] : m->sp.N;
    w1->relpos = (int *)elastori__take(a, (size_t)m->sp.N, sizeof(int));
    w1->relrow = (int *)elastori__take(a, (size_t)most + 1, sizeof(int));
    w1->head = (int *)elastori__take(a, (size_t)nsn, sizeof(int));
#ifdef ELASTORI__TILE
    w1->gather = (elastori__r *)elastori__take(a, ((size_t)most + (size_t)widest) * ELASTORI__SN_CHUNK + 1, sizeof(elastori__r));
#else
    w1->gather = (elastori__r *)elastori__take(a, (size_t)most + (size_t)widest + 1, sizeof(elastori__r));
#endif
    w1->t = (elastori__r *)elastori__take(a, (size_t)m->sp.N, sizeof(elastori__r));
    m->xblk_part = (elastori__r *)elastori__take(a, (size_t)9 * (size_t)m->nblk, sizeof(elastori__r));
    m->F_part = (elastori__r *)elastori__take(a, (size_t)3 * (size_t)m->nv, sizeof(elastori__r));
    m->sp.top_part = (elastori__r *)elastori__take(a, m->sp.snx[nsn] - m->sp.snx[m->sp.top] + 1, sizeof(elastori__r));
    if (a->overflow) return ELASTORI_ERROR_BUFFER_TOO_SMALL;
    m->sp.split = 1;
    return ELASTORI_OK;
}

/* supernodes: chains of the elimination tree, relaxed (elastori__mark_supernodes), and
   their block storage */
static elastori_result elastori__supernode_layout(elastori__sparse *sp, elastori__arena *a, int *most_out, int *widest_out) {
    int N = sp->N, k;
    {
        int s, nsn = 0, most = 0, widest = 0;
        size_t blocks = 0;
        elastori__mark_supernodes(sp, sp->sn_of);
        for (k = 0; k < N; ++k) nsn += sp->sn_of[k];
        sp->nsn = nsn;
        sp->sn = (int *)elastori__take(a, (size_t)nsn + 1, sizeof(int));
        sp->snr = (int *)elastori__take(a, (size_t)nsn + 1, sizeof(int));
        sp->snx = (size_t *)elastori__take(a, (size_t)nsn + 1, sizeof(size_t));
        sp->head = (int *)elastori__take(a, (size_t)nsn, sizeof(int));
        sp->next = (int *)elastori__take(a, (size_t)nsn, sizeof(int));
        sp->pos = (int *)elastori__take(a, (size_t)nsn, sizeof(int));
        if (a->overflow) return ELASTORI_ERROR_BUFFER_TOO_SMALL;
        for (k = 0, s = 0; k < N; ++k) if (sp->sn_of[k]) sp->sn[s++] = k;
        sp->sn[nsn] = N;
        sp->snr[0] = 0;
        sp->snx[0] = 0;
        for (s = 0; s < nsn; ++s) {
            int j0 = sp->sn[s], w = sp->sn[s + 1] - j0, ns = sp->Lnz[j0 + w - 1];
            for (k = j0; k < j0 + w; ++k) sp->sn_of[k] = s;
            sp->snr[s + 1] = sp->snr[s] + ns;
            sp->snx[s + 1] = sp->snx[s] + (size_t)(w + ns) * (size_t)w;
            if (ns > most) most = ns;
            if (w > widest) widest = w;
        }
        blocks = sp->snx[nsn];
        sp->rows = (int *)elastori__take(a, (size_t)sp->snr[nsn] + 1, sizeof(int));
#ifdef ELASTORI__TILE /* the tiled descendant updates: a block of ELASTORI__SN_CHUNK columns and its factors */
        sp->gather = (elastori__r *)elastori__take(a, ((size_t)most + (size_t)widest) * ELASTORI__SN_CHUNK + 1, sizeof(elastori__r));
#else
        sp->gather = (elastori__r *)elastori__take(a, (size_t)most + (size_t)widest + 1, sizeof(elastori__r));
#endif
        sp->relrow = (int *)elastori__take(a, (size_t)most + 1, sizeof(int));
        sp->Lx = (elastori__r *)elastori__take(a, blocks + 1, sizeof(elastori__r));
        if (a->overflow) return ELASTORI_ERROR_BUFFER_TOO_SMALL;
        if (elastori__supernode_rows(sp) != ELASTORI_OK) return ELASTORI_ERROR_INVALID_MESH;
        *most_out = most; *widest_out = widest;
        return ELASTORI_OK;
    }
}

static elastori_result elastori__sparse_supernodes(elastori_model *m, elastori__arena *a) {
    int most = 0, widest = 0;
    elastori_result res = elastori__supernode_layout(&m->sp, a, &most, &widest);
    return res != ELASTORI_OK ? res : elastori__sparse_split(m, a, most, widest);
}

/* The symbolic analysis of K = P [I, C^T; C, -eps] P^T, and the solves' vectors. The build's
   scratch (the ordering's, the pattern's counts) is given back at the end. */
static elastori_result elastori__sparse_analyse(elastori_model *m, elastori__arena *a) {
    size_t top = a->top;
    elastori_result res;
    int N = m->n + 6 * m->nv + m->ne + m->nrigid;
    m->sp.N = N;
    if ((res = elastori__sparse_order(m, a)) != ELASTORI_OK) return res;
    if ((res = elastori__sparse_pattern(m, a)) != ELASTORI_OK) return res;
    if ((res = elastori__sparse_etree(&m->sp, a)) != ELASTORI_OK) return res;
    if ((res = elastori__sparse_supernodes(m, a)) != ELASTORI_OK) return res;
    m->sp.D = (elastori__r *)elastori__take(a, (size_t)N, sizeof(elastori__r));
    m->sp.y = (elastori__r *)elastori__take(a, (size_t)N, sizeof(elastori__r));
    m->sp.b = (elastori__r *)elastori__take(a, (size_t)N, sizeof(elastori__r));
    m->sp.s = (elastori__r *)elastori__take(a, (size_t)N, sizeof(elastori__r));
    m->sp.t = (elastori__r *)elastori__take(a, (size_t)N, sizeof(elastori__r));
    { /* the serial factorization's and solves' scratch is the first bin's */
        elastori__sp_work *w0 = &m->sp.work[0];
        w0->relpos = m->sp.relpos; w0->relrow = m->sp.relrow; w0->head = m->sp.head; w0->gather = m->sp.gather; w0->t = m->sp.t;
    }
    m->sp.rhs = (elastori__r *)elastori__take(a, (size_t)N, sizeof(elastori__r));
    m->sp.full = (elastori__r *)elastori__take(a, (size_t)N, sizeof(elastori__r));
    m->sp.save = (elastori__r *)elastori__take(a, (size_t)m->n, sizeof(elastori__r));
    m->sp.g = (elastori__r *)elastori__take(a, (size_t)m->n, sizeof(elastori__r));
    if (a->overflow) return ELASTORI_ERROR_BUFFER_TOO_SMALL;
    a->top = top;
    return ELASTORI_OK;
}

/* Row r of C (full numbering) is a constraint now: not a support's equilibrium row, not the
   anchor row of a vertex without an anchor. Inactive rows hold -1 on K's diagonal. */
static int elastori__row_active(const elastori_model *m, int r) {
    if (r < 3 * m->nv) return !m->support[r / 3];
    if (r >= 3 * m->nv + m->ne && r < elastori__rigid_row0(m)) {
        int t = (r - 3 * m->nv - m->ne) / 3; /* the triple: a slot (matrix-free) or a vertex */
        return m->solver == ELASTORI_SOLVER_CG ? t < m->nanchors : m->anchor_of[t] >= 0;
    }
    return 1;
}

/* Fills the values of P K P^T from the current blocks, supports and anchors. */
static void elastori__sparse_values(elastori_model *m, elastori__r eps) {
    int u, p, k, l, e, i, q, slot = 0, N = m->sp.N;
    elastori__r *Kx = m->sp.Kx;
    const int *map = m->sp.map;
    for (k = 0; k < N; ++k) {
        int var = m->sp.perm[k];
        elastori__r d = 1;
        if (var >= m->n) d = elastori__row_active(m, var - m->n) ? -eps : -1;
        Kx[m->sp.Kp[k]] = d;
    }
    for (u = 0; u < m->nv; ++u)
        for (p = m->nb_start[u]; p < m->nb_start[u + 1]; ++p)
            for (k = 0; k < 3; ++k)
                for (l = 0; l < 3; ++l, ++slot) Kx[map[slot]] = m->support[u] ? 0 : elastori__block_entry(m, p, k, l);
    for (e = 0; e < m->ne; ++e) {
        int a = m->edge_v[2 * e], b = m->edge_v[2 * e + 1];
        const elastori__r *dv = m->wvec + 3 * e;
        elastori__r lv[3];
        elastori__length_gradient(m, e, lv);
        for (k = 0; k < 3; ++k, ++slot) Kx[map[slot]] = m->support[a] ? 0 : dv[k];
        for (k = 0; k < 3; ++k, ++slot) Kx[map[slot]] = m->support[b] ? 0 : -dv[k];
        for (k = 0; k < 3; ++k, ++slot) Kx[map[slot]] = -lv[k];
        for (k = 0; k < 3; ++k, ++slot) Kx[map[slot]] = lv[k];
        Kx[map[slot++]] = -m->soft;
    }
    for (u = 0; u < m->nv; ++u)
        for (k = 0; k < 3; ++k, ++slot) Kx[map[slot]] = m->anchor_of[u] >= 0 ? 1 : 0;
    for (i = 0; i < m->nrigid; ++i) {
        const int *hv = m->hinge[m->rigid[i]].v;
        const elastori__r *g = m->gvec + 12 * i;
        for (q = 0; q < 4; ++q)
            for (k = 0; k < 3; ++k, ++slot) Kx[map[slot]] = m->support[hv[q]] ? 0 : g[3 * q + k];
        for (q = 0; q < 4; ++q)
            for (k = 0; k < 3; ++k, ++slot) Kx[map[slot]] = g[3 * q + k];
    }
    if (m->sp.scale) /* the equilibrated Newton's diag(rows) C diag(cols): every off-diagonal entry is one of C's */
        for (k = 0; k < N; ++k)
            for (p = m->sp.Kp[k] + 1; p < m->sp.Kp[k + 1]; ++p) Kx[p] *= m->sp.scale[m->sp.perm[k]] * m->sp.scale[m->sp.perm[m->sp.Ki[p]]];
}

/* Adds to the block of supernode s (b, ld rows) the updates of descendant d whose rows
   Sd[p0 .. p1) fall in s's columns: column Sd[c] - j0 of b loses, in the rows Sd[c ..],
   sum_k L(Sd[c ..], k) D_k L(Sd[c], k) over d's columns k, summed in g and scattered once
   through relpos. Tiled builds sum ELASTORI__SN_CHUNK target columns at a time as one product
   G = L(Sd[c0 ..], :) F, F(k, j) = D_k L(Sd[c0 + j], k), in register tiles (the chunk's
   triangle above its diagonal is summed and not used); the others, and descendants too narrow
   for a tile, one column at a time with the axpy batcher. */
static void elastori__supernode_update(const elastori__sparse *sp, const elastori__sp_work *wk, int d, int p0, int p1, int j0,
                                       elastori__r *b, int ld) {
    const int wd = sp->sn[d + 1] - sp->sn[d], nsd = sp->snr[d + 1] - sp->snr[d], ldd = wd + nsd;
    const int *Sd = sp->rows + sp->snr[d], *rel = wk->relpos;
    const elastori__r *bd = sp->Lx + sp->snx[d] + wd, *Dd = sp->D + sp->sn[d];
    elastori__r *g = wk->gather;
    int c, k, r, *at = wk->relrow;
    for (r = p0; r < nsd; ++r) at[r] = rel[Sd[r]];
#ifdef ELASTORI__TILE
    if (wd >= 4 && nsd - p0 >= 8) {
        int c0, j, used;
        for (c0 = p0; c0 < p1; c0 += ELASTORI__SN_CHUNK) {
            const int nc = p1 - c0 < ELASTORI__SN_CHUNK ? p1 - c0 : ELASTORI__SN_CHUNK, len = nsd - c0;
            elastori__r *F = g + (size_t)len * (size_t)nc;
            for (k = 0, used = 0; k < wd; ++k) {
                int any = 0;
                for (j = 0; j < nc; ++j)
                    any |= (F[(size_t)k * (size_t)nc + (size_t)j] = Dd[k] * bd[(size_t)k * (size_t)ldd + (size_t)(c0 + j)]) != 0;
                used += any;
            }
            if (nc < 4 || 4 * used < 3 * wd)
                break; /* too few for a tile, or sparse factors (a flat sheet's): the column-wise updates skip the zeros */
            memset(g, 0, (size_t)len * (size_t)nc * sizeof(elastori__r));
            elastori__gemm_tiled(len, nc, wd, 1, bd + c0, (size_t)ldd, F, (size_t)nc, 1, g, 1, (size_t)len);
            for (j = 0; j < nc; ++j) {
                elastori__r *col = b + (size_t)(Sd[c0 + j] - j0) * (size_t)ld;
                const elastori__r *gj = g + (size_t)j * (size_t)len;
                const int *atc = at + c0;
                for (r = j; r < len; ++r) col[atc[r]] -= gj[r];
            }
        }
        p0 = c0;
    }
#endif
    for (c = p0; c < p1; ++c) {
        const int len = nsd - c;
        elastori__r *col = b + (size_t)(Sd[c] - j0) * (size_t)ld;
        elastori__axpy_batch bt;
        bt.n = 0;
        for (r = 0; r < len; ++r) g[r] = 0;
        for (k = 0; k < wd; ++k) { /* (a flat sheet leaves many of these factors zero) */
            const elastori__r *lk = bd + (size_t)k * (size_t)ldd, f = Dd[k] * lk[c];
            if (f != 0) elastori__batch_add(&bt, len, f, lk + c, g);
        }
        elastori__batch_flush(&bt, len, g);
        for (r = 0; r < len; ++r) col[at[c + r]] -= g[r];
    }
}

/* Adds to supernode s's block b (its relpos set) the updates of every descendant waiting in
   s's list (wk->head), each moving on to the list of the next supernode its rows reach. */
static void elastori__apply_descendants(elastori__sparse *sp, const elastori__sp_work *wk, int s, elastori__r *b) {
    const int j0 = sp->sn[s], w = sp->sn[s + 1] - j0, ld = w + sp->snr[s + 1] - sp->snr[s];
    int *head = wk->head, *next = sp->next, *pos = sp->pos, d, dn;
    for (d = head[s]; d >= 0; d = dn) {
        const int nsd = sp->snr[d + 1] - sp->snr[d], *Sd = sp->rows + sp->snr[d];
        int p0 = pos[d], p1 = p0;
        dn = next[d];
        while (p1 < nsd && Sd[p1] < j0 + w) ++p1;
        elastori__supernode_update(sp, wk, d, p0, p1, j0, b, ld);
        pos[d] = p1;
        if (p1 < nsd) { int t = sp->sn_of[Sd[p1]]; next[d] = head[t]; head[t] = d; }
    }
}

/* Supernodal left-looking LDL^T of P K_eps P^T (and of the energy's S, elastori__vchol_factor):
   supernode by supernode, the block column is assembled from K, updated by every descendant
   whose rows reach into it (each descendant waits in the list of the next supernode its rows
   reach: sp->head / sp->next, from row sp->pos), and factored as a dense block column. No
   pivoting: K_eps is quasi-definite, S positive definite when it factors. Returns 0 on a
   non-finite pivot, or one that sp->positive (not positive) or sp->zero_tol (not beyond it in
   magnitude; 0: zero) refuses. */
/* Supernodes s0 .. s1 - 1 of bin (-1: all of them). */
static int elastori__factor_supernodes(elastori__sparse *sp, const elastori__sp_work *wk, int bin, int s0, int s1) {
    const int pre_updated = sp->split && bin < 0 && s0 == sp->top, *Kp = sp->Kp, *Ki = sp->Ki;
    const elastori__r *Kx = sp->Kx;
    int *head = wk->head, *next = sp->next, *pos = sp->pos, *rel = wk->relpos;
    int s, i, q, c, p;
    for (s = s0; s < s1; ++s) {
        const int j0 = sp->sn[s], w = sp->sn[s + 1] - j0, ns = sp->snr[s + 1] - sp->snr[s], ld = w + ns;
        const int *S = sp->rows + sp->snr[s];
        elastori__r *b = sp->Lx + sp->snx[s];
        if (bin >= 0 && sp->bin[s] != bin) continue;
        for (i = 0; i < w; ++i) rel[j0 + i] = i;
        for (i = 0; i < ns; ++i) rel[S[i]] = w + i;
        if (pre_updated) { /* the bins' updates are in b (the first's) and top_part (the second's) */
            const elastori__r *part = sp->top_part + (sp->snx[s] - sp->snx[sp->top]);
            size_t k, len = (size_t)ld * (size_t)w;
            for (k = 0; k < len; ++k) b[k] += part[k];
        } else {
            memset(b, 0, (size_t)ld * (size_t)w * sizeof(elastori__r));
        }
        for (q = 0; q < w; ++q) {
            elastori__r *col = b + (size_t)q * (size_t)ld;
            col[q] += Kx[Kp[j0 + q]];
            for (p = Kp[j0 + q] + 1; p < Kp[j0 + q + 1]; ++p) col[rel[Ki[p]]] += Kx[p];
        }
        elastori__apply_descendants(sp, wk, s, b);
        /* the block column itself, left-looking: column q gets its earlier columns' updates */
        for (q = 0; q < w; ++q) {
            elastori__r *col = b + (size_t)q * (size_t)ld, dq;
            elastori__axpy_batch bt;
            bt.n = 0;
            for (c = 0; c < q; ++c) {
                const elastori__r *lc = b + (size_t)c * (size_t)ld, f = sp->D[j0 + c] * lc[q];
                if (f != 0) elastori__batch_add(&bt, ld - q, -f, lc + q, col + q);
            }
            elastori__batch_flush(&bt, ld - q, col + q);
            dq = col[q];
            if ((sp->positive ? !(dq > 0) : !(ELASTORI_FABS(dq) > sp->zero_tol)) || !elastori__finite(dq)) return 0;
            sp->D[j0 + q] = dq;
            for (i = q + 1; i < ld; ++i) col[i] /= dq;
        }
        pos[s] = 0;
        if (ns > 0) { int t = sp->sn_of[S[0]]; next[s] = head[t]; head[t] = s; }
    }
    return 1;
}

/* Runs task over items [0, n): through the host's callbacks with two workers or more, on the
   calling thread otherwise. */
static void elastori__run_tasks(const elastori_model *m, elastori_task_fn *task, int n, void *context) {
    void *handle;
    if (m->workers < 2) { task(0, n, 0, context); return; }
    handle = m->enqueue_task(task, n, 1, context, m->task_user);
    if (handle) m->finish_task(handle, m->task_user);
}

/* What a task over the two bins works on: the factorization's results (ok), or the products'
   s and K0 s (the solves work in m->sp.t and need neither). */
typedef struct elastori__sp_job {
    elastori_model *m;
    const elastori__r *s;
    elastori__r *out;
    int ok[2];
} elastori__sp_job;

static void elastori__factor_task(int begin, int end, int worker, void *context) {
    elastori__sp_job *job = (elastori__sp_job *)context;
    elastori_model *m = job->m;
    int i;
    (void)worker; /* the scratch is the subtree's, so the results do not depend on who runs it */
    for (i = begin; i < end; ++i) job->ok[i] = elastori__factor_supernodes(&m->sp, &m->sp.work[i], i, 0, m->sp.top);
}

/* A bin's descendants' updates of every top supernode, into blocks (the top's part of Lx for
   the first bin, top_part for the second), once both bins are factored: they read the bins'
   columns only, so the two bins' run at once. The top's factorization then adds the second's to
   the first's and its own entries of K (elastori__factor_supernodes). */
static void elastori__top_updates(elastori__sparse *sp, const elastori__sp_work *wk, elastori__r *blocks) {
    int *head = wk->head, *rel = wk->relpos;
    const size_t base = sp->snx[sp->top];
    int s, i;
    memset(blocks, 0, (sp->snx[sp->nsn] - base) * sizeof(elastori__r));
    for (s = sp->top; s < sp->nsn; ++s) {
        const int j0 = sp->sn[s], w = sp->sn[s + 1] - j0, ns = sp->snr[s + 1] - sp->snr[s];
        const int *S = sp->rows + sp->snr[s];
        for (i = 0; i < w; ++i) rel[j0 + i] = i;
        for (i = 0; i < ns; ++i) rel[S[i]] = w + i;
        elastori__apply_descendants(sp, wk, s, blocks + (sp->snx[s] - base));
        head[s] = -1; /* the top's own descendants come next, in the factorization */
    }
}

static void elastori__top_updates_task(int begin, int end, int worker, void *context) {
    elastori_model *m = ((elastori__sp_job *)context)->m;
    int i;
    (void)worker;
    for (i = begin; i < end; ++i) elastori__top_updates(&m->sp, &m->sp.work[i], i ? m->sp.top_part : m->sp.Lx + m->sp.snx[m->sp.top]);
}

/* Both subtrees, then their updates of the top (both at once), then the top. */
static int elastori__ldl_factor(elastori_model *m) {
    const int nsn = m->sp.nsn;
    int s;
    elastori__sp_job job;
    if (!m->sp.split) {
        for (s = 0; s < nsn; ++s) m->sp.head[s] = -1;
        return elastori__factor_supernodes(&m->sp, &m->sp.work[0], -1, 0, nsn);
    }
    for (s = 0; s < nsn; ++s) m->sp.work[0].head[s] = m->sp.work[1].head[s] = -1;
    job.m = m; job.s = NULL; job.out = NULL; job.ok[0] = job.ok[1] = 0;
    elastori__run_tasks(m, elastori__factor_task, 2, &job);
    if (!job.ok[0] || !job.ok[1]) return 0;
    elastori__run_tasks(m, elastori__top_updates_task, 2, &job);
    return elastori__factor_supernodes(&m->sp, &m->sp.work[0], -1, m->sp.top, nsn);
}

/* x = (P K P^T)^-1 applied in the unpermuted numbering: t = P b, L D L^T t' = t, x = P^T t'.
   Supernode by supernode: column q of a supernode's block is its w-1-q triangle entries
   followed by the ns entries for the rows S below. A wider supernode gathers its own t and t
   at S into g once (in that order, as its columns hold them), updates or reads g with one
   contiguous column kernel of the dense back-end per column and scatters it back once (one
   kernel call instead of two: Miura 64x64, 5.6-6.0 -> 5.1-5.2 ms a solve, best of 20).
   The two triangular solves are most of a sparse frame: Miura 16x16 / 32x32 / 64x64, 0.18 /
   0.95 / 10.4 ms a solve -> 0.11 / 0.56 / 7.6 ms against four columns at a time through an
   index list. */
/* L y = t over supernodes s0 .. s1 - 1; rows from top_col on are read and written in tt (t
   itself but for the second subtree's worker, which gathers its updates of the top's rows
   apart). */
static void elastori__forward_supernodes(const elastori__sparse *sp, elastori__r *g, int bin, int s0, int s1, elastori__r *t,
                                         elastori__r *tt, int top_col) {
    int sn, q, i;
    for (sn = s0; sn < s1; ++sn) {
        const int j0 = sp->sn[sn], w = sp->sn[sn + 1] - j0, ns = sp->snr[sn + 1] - sp->snr[sn], ld = w + ns;
        const int *S = sp->rows + sp->snr[sn];
        const elastori__r *blk = sp->Lx + sp->snx[sn];
        int own = ns, lo = 0; /* rows S[0 .. own) lie below top_col (S ascends: a binary search) */
        if (bin >= 0 && sp->bin[sn] != bin) continue;
        if (tt != t)
            while (lo < own) { int mid = lo + (own - lo) / 2; if (S[mid] < top_col) lo = mid + 1; else own = mid; }
        if (w == 1) {
            const elastori__r *l = blk + 1, tj = t[j0];
            if (tj != 0) {
                for (i = 0; i < own; ++i) t[S[i]] -= l[i] * tj;
                for (; i < ns; ++i) tt[S[i]] -= l[i] * tj;
            }
            continue;
        }
        memcpy(g, t + j0, (size_t)w * sizeof(elastori__r));
        for (i = 0; i < own; ++i) g[w + i] = t[S[i]];
        for (; i < ns; ++i) g[w + i] = tt[S[i]];
        for (q = 0; q < w; ++q) {
            const elastori__r *l = blk + (size_t)q * (size_t)ld + q + 1, tq = g[q];
            if (tq != 0) elastori__axpy_unrolled(ld - 1 - q, -tq, l, g + q + 1);
        }
        memcpy(t + j0, g, (size_t)w * sizeof(elastori__r));
        for (i = 0; i < own; ++i) t[S[i]] = g[w + i];
        for (; i < ns; ++i) tt[S[i]] = g[w + i];
    }
}

/* L^T y = t over supernodes s1 - 1 down to s0: reads the rows below each (final), writes its own. */
static void elastori__backward_supernodes(const elastori__sparse *sp, elastori__r *g, int bin, int s0, int s1, elastori__r *t) {
    int sn, q, i;
    for (sn = s1 - 1; sn >= s0; --sn) {
        const int j0 = sp->sn[sn], w = sp->sn[sn + 1] - j0, ns = sp->snr[sn + 1] - sp->snr[sn], ld = w + ns;
        const int *S = sp->rows + sp->snr[sn];
        const elastori__r *blk = sp->Lx + sp->snx[sn];
        if (bin >= 0 && sp->bin[sn] != bin) continue;
        if (w == 1) {
            const elastori__r *l = blk + 1;
            elastori__r s0v = 0;
            for (i = 0; i < ns; ++i) s0v += l[i] * t[S[i]];
            t[j0] -= s0v;
            continue;
        }
        memcpy(g, t + j0, (size_t)w * sizeof(elastori__r));
        for (i = 0; i < ns; ++i) g[w + i] = t[S[i]];
        /* from the last column down: the rows S are final, and so is the triangle below */
        for (q = w - 1; q >= 0; --q) g[q] -= elastori__dot_unrolled(ld - 1 - q, blk + (size_t)q * (size_t)ld + q + 1, g + q + 1);
        memcpy(t + j0, g, (size_t)w * sizeof(elastori__r));
    }
}

static void elastori__forward_task(int begin, int end, int worker, void *context) {
    const elastori_model *m = ((elastori__sp_job *)context)->m;
    int i;
    (void)worker;
    for (i = begin; i < end; ++i)
        elastori__forward_supernodes(&m->sp, m->sp.work[i].gather, i, 0, m->sp.top, m->sp.t, i ? m->sp.work[1].t : m->sp.t, m->sp.top_col);
}

static void elastori__backward_task(int begin, int end, int worker, void *context) {
    const elastori_model *m = ((elastori__sp_job *)context)->m;
    int i;
    (void)worker;
    for (i = begin; i < end; ++i) elastori__backward_supernodes(&m->sp, m->sp.work[i].gather, i, 0, m->sp.top, m->sp.t);
}

static void elastori__ldl_solve(const elastori_model *m, const elastori__r *b, elastori__r *x) {
    int N = m->sp.N, j;
    const elastori__r *D = m->sp.D;
    elastori__r *t = m->sp.t, *g = m->sp.gather;
    for (j = 0; j < N; ++j) t[j] = b[m->sp.perm[j]];
    if (!m->sp.split) {
        elastori__forward_supernodes(&m->sp, g, -1, 0, m->sp.nsn, t, t, N);
        for (j = 0; j < N; ++j) t[j] /= D[j];
        elastori__backward_supernodes(&m->sp, g, -1, 0, m->sp.nsn, t);
    } else {
        /* the two subtrees at once (the second one's updates of the top's rows apart, then
           added), the top alone; backwards the top first */
        elastori__sp_job job;
        elastori__r *t1 = m->sp.work[1].t;
        job.m = (elastori_model *)m; job.s = NULL; job.out = NULL;
        for (j = m->sp.top_col; j < N; ++j) t1[j] = 0;
        elastori__run_tasks(m, elastori__forward_task, 2, &job);
        for (j = m->sp.top_col; j < N; ++j) t[j] += t1[j];
        elastori__forward_supernodes(&m->sp, g, -1, m->sp.top, m->sp.nsn, t, t, N);
        for (j = 0; j < N; ++j) t[j] /= D[j];
        elastori__backward_supernodes(&m->sp, g, -1, m->sp.top, m->sp.nsn, t);
        elastori__run_tasks(m, elastori__backward_task, 2, &job);
    }
    for (j = 0; j < N; ++j) x[m->sp.perm[j]] = t[j];
}

/* One worker's part of out = K0 s with two workers: the vertices u0 .. u1 - 1 (their
   equilibrium rows of C x and their coordinates of C^T y, both gathered over the vertex's
   neighbours and edges: the equilibrium blocks are symmetric pairwise, J_uv = J_vu^T) and the
   edges e0 .. e1 - 1 (their length rows and force-density entries). Anchors and rigid hinges
   are added after both parts (elastori__kkt_apply). */
static void elastori__kkt_apply_part(const elastori_model *m, const elastori__r *s, elastori__r *out, int u0, int u1, int e0, int e1) {
    const int n = m->n, nv = m->nv;
    const elastori__r *x = s, *w = s + 3 * nv, *yeq = s + n, *ylen = s + n + 3 * nv;
    elastori__r *vx = out, *vw = out + 3 * nv, *req = out + n, *rlen = out + n + 3 * nv;
    int u, e, k, p, q;
    for (u = u0; u < u1; ++u) {
        elastori__r c0 = 0, c1 = 0, c2 = 0, t0 = 0, t1 = 0, t2 = 0; /* (C x)_u and (C^T y)_u */
        for (p = m->nb_start[u]; p < m->nb_start[u + 1]; ++p) {
            int bk = m->nb_blk[p], v = m->nb[p], live = !m->support[v];
            const elastori__r *xv = x + 3 * v, *yv = yeq + 3 * v, *blk = m->xblk + 9 * (bk >= 0 ? bk : -1 - bk);
            elastori__r a00 = blk[0], a01 = blk[1], a02 = blk[2], a10 = blk[3], a11 = blk[4], a12 = blk[5], a20 = blk[6], a21 = blk[7],
                        a22 = blk[8];
            if (bk < 0) { /* stored for (v, u): transpose */
                elastori__r tmp;
                tmp = a01; a01 = a10; a10 = tmp; tmp = a02; a02 = a20; a20 = tmp; tmp = a12; a12 = a21; a21 = tmp;
            }
            c0 += a00 * xv[0] + a01 * xv[1] + a02 * xv[2];
            c1 += a10 * xv[0] + a11 * xv[1] + a12 * xv[2];
            c2 += a20 * xv[0] + a21 * xv[1] + a22 * xv[2];
            if (live) {
                t0 += a00 * yv[0] + a01 * yv[1] + a02 * yv[2];
                t1 += a10 * yv[0] + a11 * yv[1] + a12 * yv[2];
                t2 += a20 * yv[0] + a21 * yv[1] + a22 * yv[2];
            }
        }
        for (q = m->vedge_start[u]; q < m->vedge_start[u + 1]; ++q) {
            const int ed = m->vedge[q];
            const elastori__r *dv = m->wvec + 3 * ed, sg = m->edge_v[2 * ed] == u ? 1 : -1, yl = ylen[ed] / m->l0[ed];
            c0 += sg * dv[0] * w[ed]; c1 += sg * dv[1] * w[ed]; c2 += sg * dv[2] * w[ed];
            t0 -= sg * dv[0] * yl; t1 -= sg * dv[1] * yl; t2 -= sg * dv[2] * yl;
        }
        if (m->support[u]) { req[3 * u] = -yeq[3 * u]; req[3 * u + 1] = -yeq[3 * u + 1]; req[3 * u + 2] = -yeq[3 * u + 2]; }
        else { req[3 * u] = c0; req[3 * u + 1] = c1; req[3 * u + 2] = c2; }
        vx[3 * u] = t0 + x[3 * u]; vx[3 * u + 1] = t1 + x[3 * u + 1]; vx[3 * u + 2] = t2 + x[3 * u + 2];
    }
    for (e = e0; e < e1; ++e) {
        const int a = m->edge_v[2 * e], b = m->edge_v[2 * e + 1];
        const elastori__r *dv = m->wvec + 3 * e;
        elastori__r sl = 0, sw = 0;
        for (k = 0; k < 3; ++k) {
            sl += dv[k] * (x[3 * b + k] - x[3 * a + k]);
            if (!m->support[a]) sw += dv[k] * yeq[3 * a + k];
            if (!m->support[b]) sw -= dv[k] * yeq[3 * b + k];
        }
        rlen[e] = sl / m->l0[e] - m->soft * w[e];
        vw[e] = sw - m->soft * ylen[e] + w[e];
    }
}

static void elastori__kkt_apply_task(int begin, int end, int worker, void *context) {
    const elastori__sp_job *job = (const elastori__sp_job *)context;
    const elastori_model *m = job->m;
    int i;
    (void)worker;
    for (i = begin; i < end; ++i)
        elastori__kkt_apply_part(m, job->s, job->out, i * m->nv / 2, (i + 1) * m->nv / 2, i * m->ne / 2, (i + 1) * m->ne / 2);
}

/* The anchors' and rigid hinges' terms of K0 s after the two workers' parts. */
static void elastori__kkt_apply_rest(const elastori_model *m, const elastori__r *s, elastori__r *out) {
    const int n = m->n, nv = m->nv;
    const elastori__r *x = s, *mu = s + 3 * nv + m->ne, *yeq = s + n, *yrig = s + n + elastori__rigid_row0(m);
    elastori__r *vx = out, *vmu = out + 3 * nv + m->ne, *req = out + n, *rrig = out + n + elastori__rigid_row0(m);
    int u, i, k, q;
    for (u = 0; u < nv; ++u) {
        int row = elastori__anchor_row(m, u);
        if (m->anchor_of[u] < 0) for (k = 0; k < 3; ++k) out[n + 3 * nv + m->ne + 3 * u + k] = -s[n + 3 * nv + m->ne + 3 * u + k];
        else for (k = 0; k < 3; ++k) { out[n + row + k] = x[3 * u + k]; vx[3 * u + k] += s[n + row + k]; }
    }
    for (i = 0; i < m->nrigid; ++i) {
        const elastori__hinge *hg = &m->hinge[m->rigid[i]];
        const elastori__r *g = m->gvec + 12 * i;
        elastori__r cr = 0, tm = 0;
        for (q = 0; q < 4; ++q)
            for (k = 0; k < 3; ++k) {
                int c = 3 * hg->v[q] + k;
                if (!m->support[hg->v[q]]) { req[c] += g[3 * q + k] * mu[i]; tm += g[3 * q + k] * yeq[c]; }
                cr += g[3 * q + k] * x[c];
                vx[c] += g[3 * q + k] * yrig[i];
            }
        rrig[i] = cr;
        vmu[i] = tm + mu[i];
    }
}

/* K0 s of the scaled C (sp.scale). Scratch: sp.t (free between the solves' triangular sweeps). */
static void elastori__kkt_apply_scaled(const elastori_model *m, const elastori__r *s, elastori__r *out) {
    int n = m->n, N = m->sp.N, i;
    const elastori__r *d = m->sp.scale;
    elastori__r *t = m->sp.t;
    for (i = 0; i < N; ++i) t[i] = d[i] * s[i];
    elastori__apply_CT(m, t + n, out);
    for (i = 0; i < n; ++i) out[i] = s[i] + d[i] * out[i];
    elastori__apply_C(m, t, out + n);
    for (i = n; i < N; ++i) out[i] = elastori__row_active(m, i - n) ? d[i] * out[i] : -s[i];
}

/* out = K0 s with K0 the unregularized KKT matrix (inactive rows: -1 on the diagonal). */
static void elastori__kkt_apply(const elastori_model *m, const elastori__r *s, elastori__r *out) {
    int n = m->n, i;
    if (m->sp.scale) { elastori__kkt_apply_scaled(m, s, out); return; }
    if (m->sp.split) {
        elastori__sp_job job;
        job.m = (elastori_model *)m; job.s = s; job.out = out;
        elastori__run_tasks(m, elastori__kkt_apply_task, 2, &job);
        elastori__kkt_apply_rest(m, s, out);
        return;
    }
    elastori__apply_CT(m, s + n, out);
    for (i = 0; i < n; ++i) out[i] += s[i];
    elastori__apply_C(m, s, out + n);
    for (i = 0; i < 3 * m->nv; ++i) if (m->support[i / 3]) out[n + i] = -s[n + i];
    for (i = 0; i < 3 * m->nv; ++i) if (m->anchor_of[i / 3] < 0) out[n + 3 * m->nv + m->ne + i] = -s[n + 3 * m->nv + m->ne + i];
}

/* The accuracy a sparse solve is asked for: tol, but not below the rounding floor. */
static elastori__r elastori__kkt_tol(elastori__r tol) { return tol > 256 * ELASTORI__EPS ? tol : 256 * ELASTORI__EPS; }

/* A solve whose last update is within this factor of its tolerance counts as converged: the
   refinement's floor stop and the callers' test of a solve stopped short (elastori__kkt_stalled). */
#define ELASTORI__SHORT_FACTOR 100

/* Drags from a singular root to a singular root (a flat sheet's: the last drag's correction
   took the doubled step, m->singular_drag) solve by their own rules, in double only (float's
   bottom rung of eps leaves K_eps a condition of 1e7, too little room for them): eps stays at
   its bottom rung, where every such frame needs it; a stale solve that stalls where the last
   stalled fresh one did is kept, as a refresh would not go lower (both in
   elastori__kkt_solve_kept); and a solve that contracts slowly (a few singular values of C with
   sigma^2 below eps) stops once its relative update is below ELASTORI__SINGULAR_CUT: at such a
   root Newton cuts |r| to a quarter a step whatever the step's accuracy, and the doubled step
   needs it to three digits. Measured in bench/HISTORY-2026-12-22.md (session 19). */
#ifdef ELASTORI_FLOAT
#define ELASTORI__SINGULAR_DRAG_RULES 0
#else
#define ELASTORI__SINGULAR_DRAG_RULES 1
#endif
#define ELASTORI__SINGULAR_CUT 1e-3f
static int elastori__singular_drag(const elastori_model *m) { return ELASTORI__SINGULAR_DRAG_RULES && m->singular_drag; }

/* Solves K0 s = b by iterative refinement with the kept factor of K_eps. With a fresh factor
   it converges at a rate of about eps / sigma_min(C)^2 per step; with a factor of an earlier
   state, at a rate set by how far the state has moved. It stops when the update of the
   unknowns is below tol of their size, or stagnates. On an inconsistent b (contradicting
   constraints) the unknowns still converge to the minimum-norm least-squares step while the
   row part grows along the null space of C^T; the loop watches the unknowns only. Asked for
   more than rounding allows (tol below elastori__kkt_tol's floor), it stops once the update is
   within ELASTORI__SHORT_FACTOR of the floor (where callers count a solve as converged) and a
   step no longer halves it: near the floor each further digit costs a step, or never comes (float, whose
   eps of 1e-5 makes K_eps's condition 1e5). b must not be sp.b or sp.y. Returns the steps
   taken; sp.last_ratio is the last relative update (or the error left it implies). */
static int elastori__kkt_solve(elastori_model *m, const elastori__r *b, elastori__r *s, elastori__r tol) {
    int N = m->sp.N, n = m->n, at_floor = !(tol > elastori__kkt_tol(tol)), it, i;
    elastori__r *res = m->sp.b, *delta = m->sp.y, prev = 1, ratio = 0;
    tol = elastori__kkt_tol(tol);
    memset(s, 0, (size_t)N * sizeof(elastori__r));
    memcpy(res, b, (size_t)N * sizeof(elastori__r));
    for (it = 1; it <= 40; ++it) {
        elastori__r dn, sn;
        elastori__ldl_solve(m, res, delta);
        for (i = 0; i < N; ++i) s[i] += delta[i];
        dn = elastori__vnorm(delta, n);
        sn = elastori__vnorm(s, n);
        ratio = sn > 0 ? dn / sn : 0;
        /* converged, or stalled (at the rounding floor, or a factor too stale to help). Past
           the first step the error left is about ratio rho / (1 - rho), rho = ratio / prev the
           observed contraction: with rho ~ 0.1 one step earlier than ratio itself says. */
        if (!(ratio > tol) || (it >= 3 && !(ratio < prev * (elastori__r)0.9))) break;
        if (at_floor && it >= 2 && ratio <= ELASTORI__SHORT_FACTOR * tol && !(ratio < prev * (elastori__r)0.5)) break;
        if (elastori__singular_drag(m) && it >= 4 && ratio < (elastori__r)ELASTORI__SINGULAR_CUT && !(ratio < prev * (elastori__r)0.7))
            break;
        if (it >= 2 && ratio < prev * (elastori__r)0.5) {
            elastori__r left = ratio * (ratio / prev) / (1 - ratio / prev);
            if (!(left > tol)) { ratio = left; break; } /* sp.last_ratio: the error left */
        }
        prev = ratio;
        elastori__kkt_apply(m, s, res);
        for (i = 0; i < N; ++i) res[i] = b[i] - res[i];
    }
    m->sp.last_ratio = ratio;
    for (i = 0; i < N; ++i) if (!elastori__finite(s[i])) s[i] = 0;
    return it;
}

/* ---------------------------------------------------------------------------------------- */
/* Sparse back-end: the energy's Newton step (LDL^T of the energy's matrix on the vertex graph) */
/*   Folding descends the bending energy (elastori__descend), where C is square: its Newton   */
/*   step solves C dz = rho, that is A dx + B_w dw + B_mu dmu = rho_eq (A = dF/dx, B_w =       */
/*   -l0 G^T with G the length rows' gradients), G dx - soft dw = rho_len, dx_u = rho_anc on   */
/*   anchored vertices, g_i.dx = rho_rig. With c = soft on the length rows (a small reg when  */
/*   the bars are exact) and reg on the rigid rows, dw = (G dx - rho_len) / c and dmu =        */
/*   (rho_rig - g.dx) / reg leave                                                             */
/*      S dx = -rho_eq + sum_e (l0 / c) G_e^T rho_len_e + sum_i g_i rho_rig_i / reg,          */
/*      S = -A + sum_e (l0 / c) G_e^T G_e + sum_i g_i g_i^T / reg:                             */
/*   the Hessian of the penalty function E + sum_e (l0 / c) (g_e / l0)^2 / 2 (with the         */
/*   proximal shift of -A), symmetric, with the pattern of the vertex graph in 3 x 3 blocks,  */
/*   and positive definite exactly when the step descends: a failed Cholesky is the inertia   */
/*   test on which the caller shifts. Iterative refinement on C removes reg and the anchored  */
/*   vertices' coupling. Against the KKT factor: 3 unknowns a vertex instead of 6 and no      */
/*   edge groups, and a direct solve where the minimum-norm one refines against eps /         */
/*   sigma_min(C)^2, which a flat sheet's tiny sigma_min makes slow.                           */
/* ---------------------------------------------------------------------------------------- */

/* the regularization of the exact rows, as a bar stiffness in units of the force-density scale */
#ifdef ELASTORI_FLOAT
#define ELASTORI__KAPPA_REG 1e4f
#else
#define ELASTORI__KAPPA_REG 1e10
#endif

/* S's lower triangle in the elimination order, column by column with the diagonal first, as
   the supernodal factorization reads it: entry (3 pinv[v] + l, 3 k + i) is entry (i, l) of S's
   block (u, v), u = order[k] (S is symmetric). Writes the row indices or the values, whichever
   is given. */
static void elastori__vchol_columns(const elastori_model *m, int *Ki, elastori__r *Kx) {
    const elastori__vchol *c = &m->vc;
    int k, i, l, p, at = 0;
    for (k = 0; k < m->nv; ++k) {
        const int u = c->order[k];
        const elastori__r *d = c->S + 9 * (size_t)m->nb_start[u];
        for (i = 0; i < 3; ++i) {
            for (l = i; l < 3; ++l, ++at) {
                if (Ki) Ki[at] = 3 * k + l;
                if (Kx) Kx[at] = d[3 * l + i];
            }
            for (p = m->nb_start[u] + 1; p < m->nb_start[u + 1]; ++p) {
                const int r = c->pinv[m->nb[p]];
                if (r < k) continue;
                for (l = 0; l < 3; ++l, ++at) {
                    if (Ki) Ki[at] = 3 * r + l;
                    if (Kx) Kx[at] = c->S[9 * (size_t)p + 3 * (size_t)i + (size_t)l];
                }
            }
        }
    }
}

/* The energy factor's symbolic analysis in the KKT factor's vertex order: S's pattern, its
   elimination tree and supernodes (the KKT factor's code), and the solves' vectors. */
static elastori_result elastori__vchol_analyse(elastori_model *m, elastori__arena *a, const int *order) {
    elastori__vchol *c = &m->vc;
    elastori__sparse *sp;
    int V = m->nv, N = 3 * V, k, p, most = 0, widest = 0;
    elastori_result res;
    c->order = (int *)elastori__take(a, (size_t)V, sizeof(int));
    c->pinv = (int *)elastori__take(a, (size_t)V, sizeof(int));
    c->sp = sp = (elastori__sparse *)elastori__take(a, 1, sizeof(elastori__sparse));
    c->S = (elastori__r *)elastori__take(a, (size_t)9 * (size_t)m->nnb, sizeof(elastori__r));
    if (a->overflow) return ELASTORI_ERROR_BUFFER_TOO_SMALL;
    for (k = 0; k < V; ++k) { c->order[k] = order[k]; c->pinv[order[k]] = k; }
    memset(sp, 0, sizeof *sp);
    sp->N = N;
    sp->positive = 1;
    sp->Kp = (int *)elastori__take(a, (size_t)N + 1, sizeof(int));
    if (a->overflow) return ELASTORI_ERROR_BUFFER_TOO_SMALL;
    sp->Kp[0] = 0;
    for (k = 0; k < V; ++k) { /* column 3 k + i: its vertex's rows from i on, 3 for each later neighbour */
        int u = c->order[k], up = 0, i;
        for (p = m->nb_start[u] + 1; p < m->nb_start[u + 1]; ++p) up += c->pinv[m->nb[p]] > k;
        for (i = 0; i < 3; ++i) sp->Kp[3 * k + i + 1] = sp->Kp[3 * k + i] + 3 - i + 3 * up;
    }
    sp->Ki = (int *)elastori__take(a, (size_t)sp->Kp[N], sizeof(int));
    sp->Kx = (elastori__r *)elastori__take(a, (size_t)sp->Kp[N], sizeof(elastori__r));
    if (a->overflow) return ELASTORI_ERROR_BUFFER_TOO_SMALL;
    elastori__vchol_columns(m, sp->Ki, NULL);
    if ((res = elastori__sparse_etree(sp, a)) != ELASTORI_OK) return res;
    if ((res = elastori__supernode_layout(sp, a, &most, &widest)) != ELASTORI_OK) return res;
    sp->D = (elastori__r *)elastori__take(a, (size_t)N, sizeof(elastori__r));
    sp->work[0].relpos = sp->relpos; sp->work[0].relrow = sp->relrow; sp->work[0].head = sp->head;
    sp->work[0].gather = sp->gather;
    c->b = (elastori__r *)elastori__take(a, (size_t)N, sizeof(elastori__r));
    c->rho = (elastori__r *)elastori__take(a, (size_t)elastori__full_rows(m), sizeof(elastori__r));
    c->rfull = (elastori__r *)elastori__take(a, (size_t)elastori__full_rows(m), sizeof(elastori__r));
    c->acc_rows = (elastori__r *)elastori__take(a, (size_t)elastori__full_rows(m), sizeof(elastori__r));
    c->dz = (elastori__r *)elastori__take(a, (size_t)m->n, sizeof(elastori__r));
    c->hb = (elastori__r *)elastori__take(a, (size_t)4 * (size_t)m->nh + 1, sizeof(elastori__r));
    c->keep = (elastori__r *)elastori__take(a, (size_t)2 * (size_t)m->n, sizeof(elastori__r));
    return a->overflow ? ELASTORI_ERROR_BUFFER_TOO_SMALL : ELASTORI_OK;
}

/* S from the current blocks (elastori__jacobian_blocks at the state, with the proximal shift);
   an anchored vertex's block row and column are the identity's (its step is known). */
static void elastori__vchol_assemble(elastori_model *m, elastori__r reg, elastori__r delta) {
    elastori__r *S = m->vc.S, c_len = m->soft > 0 ? m->soft : reg;
    int u, p, k, l, e, i, q, t;
    for (u = 0; u < m->nv; ++u)
        for (p = m->nb_start[u]; p < m->nb_start[u + 1]; ++p)
            for (k = 0; k < 3; ++k)
                for (l = 0; l < 3; ++l) S[9 * p + 3 * k + l] = -elastori__block_entry(m, p, k, l);
    for (e = 0; e < m->ne; ++e) {
        int a = m->edge_v[2 * e], b = m->edge_v[2 * e + 1];
        elastori__r *saa = S + 9 * m->nb_start[a], *sbb = S + 9 * m->nb_start[b];
        elastori__r *sab = S + 9 * elastori__block_index(m, a, b), *sba = S + 9 * elastori__block_index(m, b, a);
        elastori__r lv[3], coef = m->l0[e] / c_len;
        elastori__length_gradient(m, e, lv);
        for (k = 0; k < 3; ++k)
            for (l = 0; l < 3; ++l) {
                elastori__r v = coef * lv[k] * lv[l];
                saa[3 * k + l] += v; sbb[3 * k + l] += v;
                sab[3 * k + l] -= v; sba[3 * k + l] -= v;
            }
    }
    for (i = 0; i < m->nrigid; ++i) {
        const int *hv = m->hinge[m->rigid[i]].v;
        const elastori__r *g = m->gvec + 12 * i;
        for (q = 0; q < 4; ++q)
            for (t = 0; t < 4; ++t) {
                elastori__r *blk = S + 9 * elastori__block_index(m, hv[q], hv[t]);
                for (k = 0; k < 3; ++k)
                    for (l = 0; l < 3; ++l) blk[3 * k + l] += g[3 * q + k] * g[3 * t + l] / reg;
            }
    }
    for (u = 0; u < m->nv; ++u) {
        if (!m->support[u]) continue;
        for (p = m->nb_start[u]; p < m->nb_start[u + 1]; ++p) {
            memset(S + 9 * p, 0, 9 * sizeof(elastori__r));
            memset(S + 9 * elastori__block_index(m, m->nb[p], u), 0, 9 * sizeof(elastori__r));
        }
        S[9 * m->nb_start[u]] = S[9 * m->nb_start[u] + 4] = S[9 * m->nb_start[u] + 8] = 1;
    }
    for (u = 0; u < m->nv; ++u)
        if (!m->support[u]) for (k = 0; k < 3; ++k) S[9 * m->nb_start[u] + 4 * k] += delta;
}

/* S = L D L^T: S's values (elastori__vchol_columns) factored by the KKT factor's supernodal
   code with positive pivots required; 0 when S is not positive definite. */
static int elastori__vchol_factor(elastori_model *m) {
    elastori__sparse *sp = m->vc.sp;
    int s;
    elastori__vchol_columns(m, NULL, sp->Kx);
    for (s = 0; s < sp->nsn; ++s) sp->head[s] = -1;
    return elastori__factor_supernodes(sp, &sp->work[0], -1, 0, sp->nsn);
}

/* S's inertia: the count of negative pivots of S = L D L^T (Sylvester's law), or -1 at a pivot
   within zero_tol of 0 (its sign is rounding). */
static int elastori__vchol_negative_pivots(elastori_model *m, elastori__r zero_tol) {
    elastori__sparse *sp = m->vc.sp;
    int j, neg = 0, ok;
    sp->positive = 0;
    sp->zero_tol = zero_tol;
    ok = elastori__vchol_factor(m);
    sp->positive = 1;
    if (!ok) return -1;
    for (j = 0; j < sp->N; ++j) neg += sp->D[j] < 0;
    return neg;
}

/* b = S^-1 b, b in the elimination order (3 per vertex) */
static void elastori__vchol_solve(const elastori_model *m, elastori__r *b) {
    const elastori__sparse *sp = m->vc.sp;
    int j;
    elastori__forward_supernodes(sp, sp->gather, -1, 0, sp->nsn, b, b, sp->N);
    for (j = 0; j < sp->N; ++j) b[j] /= sp->D[j];
    elastori__backward_supernodes(sp, sp->gather, -1, 0, sp->nsn, b);
}

/* dz with the regularized rows: C_reg dz = rho (full rows), through the factor of S. The pins'
   steps are their anchor rows; their coupling to the other vertices, S's columns of the pins
   times those steps, is the right-hand side's formula applied to C times them (rho_eff). */
static void elastori__vchol_correction(elastori_model *m, elastori__r reg, const elastori__r *rho, elastori__r *dz) {
    const elastori__vchol *c = &m->vc;
    const elastori__r *rlen, *rrig, *reff = rho;
    elastori__r c_len = m->soft > 0 ? m->soft : reg, *dx = dz, *b = c->b;
    int u, e, i, q, k, mr = elastori__full_rows(m);
    if (m->nsupports > 0) {
        memset(dz, 0, (size_t)m->n * sizeof(elastori__r));
        for (u = 0; u < m->nv; ++u)
            if (m->support[u]) for (k = 0; k < 3; ++k) dx[3 * u + k] = rho[elastori__anchor_row(m, u) + k];
        elastori__apply_C(m, dz, c->acc_rows);
        for (i = 0; i < mr; ++i) c->acc_rows[i] = rho[i] - c->acc_rows[i];
        reff = c->acc_rows;
    }
    rlen = reff + 3 * m->nv; rrig = reff + elastori__rigid_row0(m);
    for (u = 0; u < m->nv; ++u)
        if (!m->support[u]) for (k = 0; k < 3; ++k) dx[3 * u + k] = -reff[3 * u + k];
    for (e = 0; e < m->ne; ++e) {
        int a = m->edge_v[2 * e], bv = m->edge_v[2 * e + 1];
        elastori__r lv[3], coef = m->l0[e] / c_len * rlen[e];
        elastori__length_gradient(m, e, lv);
        for (k = 0; k < 3; ++k) {
            if (!m->support[a]) dx[3 * a + k] -= coef * lv[k];
            if (!m->support[bv]) dx[3 * bv + k] += coef * lv[k];
        }
    }
    for (i = 0; i < m->nrigid; ++i) {
        const int *hv = m->hinge[m->rigid[i]].v;
        const elastori__r *g = m->gvec + 12 * i;
        for (q = 0; q < 4; ++q)
            if (!m->support[hv[q]]) for (k = 0; k < 3; ++k) dx[3 * hv[q] + k] += g[3 * q + k] * rrig[i] / reg;
    }
    for (k = 0; k < m->nv; ++k) memcpy(b + 3 * k, dx + 3 * c->order[k], 3 * sizeof(elastori__r));
    elastori__vchol_solve(m, b);
    for (k = 0; k < m->nv; ++k) if (!m->support[c->order[k]]) memcpy(dx + 3 * c->order[k], b + 3 * k, 3 * sizeof(elastori__r));
    rlen = rho + 3 * m->nv; rrig = rho + elastori__rigid_row0(m);
    for (e = 0; e < m->ne; ++e) {
        int a = m->edge_v[2 * e], bv = m->edge_v[2 * e + 1];
        elastori__r lv[3], gdx = 0;
        elastori__length_gradient(m, e, lv);
        for (k = 0; k < 3; ++k) gdx += lv[k] * (dx[3 * bv + k] - dx[3 * a + k]);
        dz[3 * m->nv + e] = (gdx - rlen[e]) / c_len;
    }
    for (i = 0; i < m->nrigid; ++i) {
        const int *hv = m->hinge[m->rigid[i]].v;
        const elastori__r *g = m->gvec + 12 * i;
        elastori__r gdx = 0;
        for (q = 0; q < 4; ++q) for (k = 0; k < 3; ++k) gdx += g[3 * q + k] * dx[3 * hv[q] + k];
        dz[3 * m->nv + m->ne + i] = (rrig[i] - gdx) / reg;
    }
}

/* The energy's Cholesky applies: reserved, and C square vertex by vertex, every support a
   fixed pin (a support without an anchor has an unknown position and no equilibrium rows; an
   anchor off a support has both its equilibrium and its anchor rows). */
static int elastori__vchol_usable(const elastori_model *m) {
    int u;
    if (!m->vc.S) return 0;
    for (u = 0; u < m->nv; ++u) if (!m->support[u] != (m->anchor_of[u] < 0)) return 0;
    return 1;
}

/* delta of elastori__energy_step: ten rounding units of S's stiffest rows (the bars') */
static elastori__r elastori__rigid_shift(const elastori_model *m) {
    elastori__r kappa = m->soft > 0 ? 1 / m->soft : ELASTORI__KAPPA_REG * m->scale;
    return 10 * ELASTORI__EPS * kappa;
}

/* The energy's Newton step: dz solving C dz = -r (r in compact rows, C of the current blocks)
   to tol of |r|, by the factor of S + delta I and iterative refinement. A free sheet's rigid
   motions are zero-energy directions of S (rounding gives them either sign): a small delta
   keeps the factor; refinement removes it (the residual has no rigid component). Returns
   |r + C dz| / |r|, or -1 when S + delta I is not positive definite. */
static elastori__r elastori__energy_step(elastori_model *m, const elastori__r *r, elastori__r *dz, elastori__r tol, elastori__r delta,
                                         elastori_info *info) {
    elastori__vchol *c = &m->vc;
    int n = m->n, mr = elastori__full_rows(m), i, it;
    elastori__r reg = 1 / (ELASTORI__KAPPA_REG * m->scale), rn, on = 0, prev = 0;
    elastori__vchol_assemble(m, reg, delta);
    m->factor_count++;
    if (!elastori__vchol_factor(m)) return -1;
    elastori__rows_to_full(m, r, c->rfull);
    for (i = 0; i < mr; ++i) c->rho[i] = -c->rfull[i];
    rn = elastori__vnorm(c->rho, mr);
    memset(dz, 0, (size_t)n * sizeof(elastori__r));
    if (!(rn > 0)) return 0;
    for (it = 0; it < 8; ++it) {
        elastori__vchol_correction(m, reg, c->rho, c->dz);
        for (i = 0; i < n; ++i) dz[i] += c->dz[i];
        if (info) info->refinements++;
        elastori__apply_C(m, dz, c->rho);
        for (i = 0; i < mr; ++i) c->rho[i] = -c->rfull[i] - c->rho[i];
        on = elastori__vnorm(c->rho, mr);
        if (!(on > tol * rn) || (it > 0 && !(on < (elastori__r)0.5 * prev))) break;
        prev = on;
    }
    return elastori__all_finite(dz, n) ? on / rn : -1;
}

/* ---------------------------------------------------------------------------------------- */
/* Matrix-free back-end: products with the blocks only                                       */
/*   Projection: CG on (C C^T) y = C d0, preconditioned by diag(C C^T), d = d0 - C^T y; the    */
/*   dual y is kept as the next frame's start (a primal warm start would keep a null-space    */
/*   component). Newton: LSQR from 0 on the row-scaled system D^-1/2 C dz = -D^-1/2 r, the    */
/*   minimum-norm least-squares step, also when r is slightly inconsistent (CGNE diverges     */
/*   there). Row scaling leaves consistent solutions unchanged and cuts iterations.           */
/* ---------------------------------------------------------------------------------------- */

/* settings.time_budget: the frame's deadline passed (only inside elastori_step) */
static int elastori__out_of_time(const elastori_model *m) { return m->clock && !(m->clock(m->clock_user) < m->deadline); }

/* The squared norms of C's rows (full row numbering; anchor rows 1). */
static void elastori__row_norms2(const elastori_model *m, elastori__r *d) {
    int nv = m->nv, u, p, k, l, e, i, q, R = elastori__full_rows(m);
    memset(d, 0, (size_t)R * sizeof(elastori__r));
    for (u = 0; u < nv; ++u)
        for (p = m->nb_start[u]; p < m->nb_start[u + 1]; ++p)
            for (k = 0; k < 3; ++k)
                for (l = 0; l < 3; ++l) { elastori__r c = elastori__block_entry(m, p, k, l); d[3 * u + k] += c * c; }
    for (e = 0; e < m->ne; ++e) {
        const elastori__r *dv = m->wvec + 3 * e;
        for (k = 0; k < 3; ++k) { d[3 * m->edge_v[2 * e] + k] += dv[k] * dv[k]; d[3 * m->edge_v[2 * e + 1] + k] += dv[k] * dv[k]; }
        d[3 * nv + e] = 2 * elastori__dot(dv, dv) / (m->l0[e] * m->l0[e]) + m->soft * m->soft;
    }
    for (i = 3 * nv + m->ne; i < elastori__rigid_row0(m); ++i) d[i] = 1;
    for (i = 0; i < m->nrigid; ++i) {
        const int *hv = m->hinge[m->rigid[i]].v;
        const elastori__r *g = m->gvec + 12 * i;
        for (q = 0; q < 4; ++q)
            for (k = 0; k < 3; ++k) {
                d[3 * hv[q] + k] += g[3 * q + k] * g[3 * q + k];
                d[elastori__rigid_row0(m) + i] += g[3 * q + k] * g[3 * q + k];
            }
    }
}

/* The row scaling s = diag(C C^T)^-1/2: one over the norm of every row (1 for inactive rows,
   which stay zero). Jacobi preconditioning of C C^T is s^2; LSQR solves with diag(s) C. */
static void elastori__cg_row_scaling(elastori_model *m) {
    int i, R = elastori__full_rows(m);
    elastori__r *d = m->cg.scale;
    elastori__row_norms2(m, d);
    for (i = 0; i < R; ++i) d[i] = d[i] > 0 ? 1 / ELASTORI_SQRT(d[i]) : 1;
}

static elastori__r elastori__dotn(const elastori__r *a, const elastori__r *b, int n) {
    elastori__r s = 0;
    int i;
    for (i = 0; i < n; ++i) s += a[i] * b[i];
    return s;
}

/* d = d0 - C^T y with (C C^T) y = C d0 by preconditioned CG from the kept y. Returns the
   iterations. */
static int elastori__cg_project(elastori_model *m, const elastori__r *d0, elastori__r *d, elastori__r tol, int maxit) {
    int R = elastori__full_rows(m), n = m->n, it, i;
    if (tol < 64 * ELASTORI__EPS) tol = 64 * ELASTORI__EPS;
    elastori__r *y = m->cg.y, *r = m->cg.r, *p = m->cg.p, *q = m->cg.q, *t = m->cg.t, *s = m->cg.scale, rz, bnorm;
    elastori__apply_C(m, d0, r);                       /* r = C d0 - C C^T y */
    bnorm = elastori__vnorm(r, R);
    for (i = 0; i < R; ++i) if (!elastori__finite(y[i])) y[i] = 0;
    elastori__apply_CT(m, y, t);
    elastori__apply_C(m, t, q);
    for (i = 0; i < R; ++i) r[i] -= q[i];
    /* Jacobi: the preconditioned residual is s^2 r, formed where it is used */
    rz = 0;
    for (i = 0; i < R; ++i) { p[i] = s[i] * s[i] * r[i]; rz += r[i] * p[i]; }
    for (it = 0; it < maxit; ++it) {
        elastori__r alpha, pq, rz1;
        /* |C d| = |r|: the projection's own residual */
        if (!(elastori__vnorm(r, R) > tol * bnorm)) break;
        if ((it & 63) == 63 && elastori__out_of_time(m)) break;
        elastori__apply_CT(m, p, t);
        pq = elastori__dotn(t, t, n); /* p^T C C^T p = |C^T p|^2 */
        if (!(pq > 0)) break;
        alpha = rz / pq;
        for (i = 0; i < R; ++i) y[i] += alpha * p[i];
        elastori__apply_C(m, t, q);
        rz1 = 0;
        for (i = 0; i < R; ++i) { r[i] -= alpha * q[i]; rz1 += s[i] * s[i] * r[i] * r[i]; }
        for (i = 0; i < R; ++i) p[i] = s[i] * s[i] * r[i] + (rz1 / rz) * p[i];
        rz = rz1;
    }
    elastori__apply_CT(m, y, t);
    for (i = 0; i < n; ++i) d[i] = d0[i] - t[i];
    return it;
}

/* dz = -C+ rhs by LSQR on the row-scaled system (Paige and Saunders' recurrences). rhs is in
   the compact row numbering (elastori__rows). Stops at a relative residual of tol (consistent
   rows) or when the normal equations hold to ls_tol (a least-squares solution): a loose tol
   must not loosen the second test, which an ill-conditioned C passes early. Returns
   |rhs + C dz| / |rhs|. */
static elastori__r elastori__cg_lsqr(elastori_model *m, const elastori__r *rhs, elastori__r *dz, elastori__r tol, elastori__r ls_tol,
                                     int maxit, int *iters) {
    int R = elastori__full_rows(m), n = m->n, it, i;
    elastori__r *u = m->cg.r, *s = m->cg.scale, *v = m->cg.v, *w = m->cg.w, *t = m->cg.t, *Cx = m->cg.q;
    elastori__r alpha, beta, phibar, rhobar, bnorm, anorm = 0, rn;
    if (tol < 64 * ELASTORI__EPS) tol = 64 * ELASTORI__EPS;
    if (ls_tol < 64 * ELASTORI__EPS) ls_tol = 64 * ELASTORI__EPS;
    /* scaled right-hand side b = -D^-1/2 rhs */
    elastori__rows_to_full(m, rhs, u);
    for (i = 0; i < R; ++i) u[i] = -u[i] * s[i];
    memset(dz, 0, (size_t)n * sizeof(elastori__r));
    beta = elastori__vnorm(u, R);
    bnorm = beta;
    *iters = 0;
    if (!(beta > 0)) return 0;
    for (i = 0; i < R; ++i) u[i] /= beta;
    for (i = 0; i < R; ++i) Cx[i] = u[i] * s[i];
    elastori__apply_CT(m, Cx, v);
    alpha = elastori__vnorm(v, n);
    if (alpha > 0) for (i = 0; i < n; ++i) v[i] /= alpha;
    memcpy(w, v, (size_t)n * sizeof(elastori__r));
    phibar = beta; rhobar = alpha;
    for (it = 0; it < maxit; ++it) {
        elastori__r rho, c, sn, theta, phi;
        if ((it & 63) == 63 && elastori__out_of_time(m)) break;
        /* u = A v - alpha u, A = D^-1/2 C */
        elastori__apply_C(m, v, Cx);
        for (i = 0; i < R; ++i) u[i] = Cx[i] * s[i] - alpha * u[i];
        beta = elastori__vnorm(u, R);
        anorm = ELASTORI_SQRT(anorm * anorm + alpha * alpha + beta * beta);
        if (beta > 0) for (i = 0; i < R; ++i) u[i] /= beta;
        /* v = A^T u - beta v */
        for (i = 0; i < R; ++i) Cx[i] = u[i] * s[i];
        elastori__apply_CT(m, Cx, t);
        for (i = 0; i < n; ++i) v[i] = t[i] - beta * v[i];
        alpha = elastori__vnorm(v, n);
        if (alpha > 0) for (i = 0; i < n; ++i) v[i] /= alpha;
        rho = ELASTORI_SQRT(rhobar * rhobar + beta * beta);
        if (!(rho > 0)) break;
        c = rhobar / rho; sn = beta / rho;
        theta = sn * alpha; rhobar = -c * alpha;
        phi = c * phibar; phibar = sn * phibar;
        for (i = 0; i < n; ++i) { dz[i] += (phi / rho) * w[i]; w[i] = v[i] - (theta / rho) * w[i]; }
        /* consistent: |r| small; least squares: |A^T r| = phibar alpha |c| small */
        if (!(phibar > tol * bnorm) || !(phibar * alpha * ELASTORI_FABS(c) > ls_tol * anorm * phibar)) { ++it; break; }
    }
    *iters = it;
    elastori__apply_C(m, dz, Cx);
    elastori__rows_to_full(m, rhs, u);
    for (i = 0; i < R; ++i) Cx[i] += u[i];
    rn = elastori__vnorm(u, R);
    return rn > 0 ? elastori__vnorm(Cx, R) / rn : 0;
}

/* ---------------------------------------------------------------------------------------- */
/* Sparse back-end: the kept factor, its rank and its solves                                */
/* ---------------------------------------------------------------------------------------- */

/* The KKT matrix is regularized by eps: K_eps = [[I, C^T], [C, -eps I]]. Refinement with a
   fresh factor removes the regularization at a rate of eps / (eps + sigma^2) per step for each
   singular value sigma of C, so near a singular state (sigma^2 << eps) it stalls and Newton stops
   converging. Then eps is lowered, a factor of 100 at a time down to ELASTORI__KKT_EPS_MIN (a
   smaller eps makes refinement faster but least-squares solves on inconsistent rows less
   accurate, by about machine epsilon / eps times cond(C)), and raised back one rung at a time
   while fresh solves converge in a few steps (but on singular-root drags: see
   ELASTORI__SINGULAR_DRAG_RULES). */
#ifdef ELASTORI_FLOAT
#define ELASTORI__KKT_EPS 1e-5f
#define ELASTORI__KKT_EPS_MIN 1e-7f
#else
#define ELASTORI__KKT_EPS 1e-8
#define ELASTORI__KKT_EPS_MIN 1e-14
#endif

/* Sparse factor policy: the LDL^T of an earlier state is kept as the refinement's
   preconditioner while it pays. The steps that solves with the stale factor take beyond a
   fresh factor's add up (a fresh factor's steps for the same accuracy: from the contraction
   per step of the last fresh solve); once they exceed what one factorization costs
   (sp.refresh_cost, in steps), the next factorization request refreshes it: the rent-or-buy
   rule, never more than twice the best choice made in hindsight. Refreshed at once when a
   solve fails to converge, and whenever supports, anchors, stiffness or the force-density
   scale change. Against refreshing when one solve needs 8 more steps than a fresh one (the
   rule while a factorization cost ~100 solves), scripted drag at tolerance 1e-9 / linear 1e-6,
   interleaved runs: Miura 32x32 19.0 -> 10.7 refinement steps and 0.03 -> 0.22 factorizations
   a frame, mean frame 14.0-14.7 -> 11.1-11.7 ms, median 12.5-13.1 -> 8.8-9.4 ms; at the
   default tolerances 23.9 -> 16.4 steps, mean 18.9-23.6 -> 16.8-18.2 ms; 64x64 unchanged (no
   refresh pays within 24 frames). */
#define ELASTORI__EASY_STEPS 3 /* a fresh solve this quick lets eps climb back a rung */
/* A fresh factor's refinement contracts by about eps / sigma_min^2 a step: one slower than this
   at the default eps makes the model's eps a hundred times smaller from then on, its highest
   rung (Miura 64x64: 11 steps to 1e-12 at 1e-8, 0.05 a step; after it 3). Not in float, whose
   ladder has one rung below the default: there a contradiction's least-squares step loses the
   accuracy its report needs (an infeasible anchor test then ends unfinished). */
#define ELASTORI__SLOW_RATE 0.03f
#ifdef ELASTORI_FLOAT
#define ELASTORI__SLOW_RULE 0
#else
#define ELASTORI__SLOW_RULE 1
#endif

static elastori__r elastori__kkt_eps(const elastori_model *m) { return m->sp.eps > 0 ? m->sp.eps : ELASTORI__KKT_EPS; }
static elastori__r elastori__kkt_top_eps(const elastori_model *m) {
    return m->sp.slow ? ELASTORI__KKT_EPS * (elastori__r)1e-2 : ELASTORI__KKT_EPS;
}

/* The rank of C by inertia: the eigenvalues of [delta I, (D C)^T; D C, delta I] are delta +-
   sigma_i(D C) (and delta), so its negative pivots in an LDL^T count the singular values of the
   row-equilibrated D C (D = 1 / row norms; rank(D C) = rank(C), and a sliver's rows, 1 / h^2
   larger than the others, no longer set the scale) above delta. It is congruent to [delta I,
   C^T; C, delta D^-2], which the KKT factor's own pattern and order hold (the shift keeps its
   pivots from 0 up to a growth of sigma_max^2 / delta). Rounding perturbs the eigenvalues by
   about eps sigma_max^2 / delta, hence delta = max(rank_tolerance, 2 sqrt(eps)) sigma_max,
   sigma_max of D C from 30 power iterations (from below, to a few digits). Overwrites the kept
   factor; -2 if the factorization or the estimate failed. */
static int elastori__sparse_rank(elastori_model *m, const elastori__r *z, elastori__r rank_tol, elastori__r *v, elastori__r *y,
                                 elastori__r *rn2) {
    int k, it, negative = 0, inactive = 0, rows = elastori__full_rows(m);
    elastori__r smax = 0, delta, floor_tol = 2 * ELASTORI_SQRT(ELASTORI__EPS);
    elastori__jacobian_blocks(m, z);
    elastori__row_norms2(m, rn2);
    for (k = 0; k < rows; ++k) if (!(rn2[k] > 0)) rn2[k] = 1;
    for (k = 0; k < m->n; ++k) v[k] = 1 + (elastori__r)(k % 7) / 7; /* not orthogonal to the top vector in practice */
    for (it = 0; it < 30; ++it) {
        elastori__r nv;
        elastori__apply_C(m, v, y);
        for (k = 0; k < rows; ++k) y[k] /= rn2[k]; /* D^2 C v */
        elastori__apply_CT(m, y, v);
        nv = elastori__vnorm(v, m->n);
        if (!(nv > 0) || !elastori__finite(nv)) return nv == 0 ? 0 : -2;
        smax = ELASTORI_SQRT(nv);
        for (k = 0; k < m->n; ++k) v[k] /= nv;
    }
    delta = (rank_tol > floor_tol ? rank_tol : floor_tol) * smax;
    elastori__sparse_values(m, 1);
    for (k = 0; k < m->sp.N; ++k) {
        int var = m->sp.perm[k], row = var - m->n;
        int inact = row >= 0 && !elastori__row_active(m, row);
        m->sp.Kx[m->sp.Kp[k]] = inact ? -1 : row >= 0 ? delta * rn2[row] : delta;
        inactive += inact;
    }
    m->sp.valid = 0;
    m->factor_count++;
    if (!elastori__ldl_factor(m)) return -2;
    for (k = 0; k < m->sp.N; ++k) negative += m->sp.D[k] < 0;
    return negative - inactive;
}

static int elastori__sparse_refactor(elastori_model *m) {
    elastori__sparse_values(m, elastori__kkt_eps(m));
    m->factor_count++;
    m->sp.valid = elastori__ldl_factor(m);
    m->sp.fresh = m->sp.valid;
    m->sp.refresh = 0;
    m->sp.waste = 0;
    return m->sp.valid;
}

/* Evaluates C at z; factors K when the kept factor is not good enough (see the policy). */
static int elastori__sparse_factor(elastori_model *m, const elastori__r *z, elastori__r rank_tol) {
    (void)rank_tol; /* the KKT factor reveals no rank */
    elastori__jacobian_blocks(m, z);
    m->sp.fresh = 0;
    if (!m->sp.valid || m->sp.refresh) return elastori__sparse_refactor(m) ? -1 : -2;
    return -1;
}

/* A solve stopped short of tol (by more than ELASTORI__SHORT_FACTOR). */
static int elastori__kkt_stalled(const elastori_model *m, elastori__r tol) {
    return !(m->sp.last_ratio <= ELASTORI__SHORT_FACTOR * elastori__kkt_tol(tol));
}

/* Lowers eps while a solve with a fresh factor stalls. */
static int elastori__kkt_lower_eps(elastori_model *m, const elastori__r *b, elastori__r *s, elastori__r tol) {
    int total = 0;
    while (m->sp.fresh && elastori__kkt_stalled(m, tol) && elastori__kkt_eps(m) > ELASTORI__KKT_EPS_MIN) {
        m->sp.eps = elastori__kkt_eps(m) * (elastori__r)1e-2;
        if (!elastori__sparse_refactor(m)) break;
        total += elastori__kkt_solve(m, b, s, tol);
    }
    return total;
}

/* One KKT solve with the kept factor; when it stops short of tol (by a factor of 100) with a
   stale factor, the factor is refreshed and the solve repeated; with lower_eps, a fresh factor
   that still stalls has its eps lowered (a consistent system, where that only helps). The
   steps a stale solve takes beyond a fresh one's count towards a refresh (see the policy). */
static int elastori__kkt_solve_kept(elastori_model *m, const elastori__r *b, elastori__r *s, elastori__r tol, int lower_eps) {
    int it = elastori__kkt_solve(m, b, s, tol), total = it;
    if (!m->sp.fresh) {
        /* a singular-root drag's stale solve stalled no higher than twice where the last stalled
           fresh one did, at the same eps: a refresh would not lower it */
        int at_floor = elastori__singular_drag(m) && m->sp.floor > 0 && m->sp.floor_eps == elastori__kkt_eps(m) &&
                       m->sp.last_ratio <= 2 * m->sp.floor;
        if (!elastori__kkt_stalled(m, tol) || at_floor) {
            elastori__r fresh = 1 + (m->sp.fresh_rate < 0 ? ELASTORI_LOG(elastori__kkt_tol(tol)) / m->sp.fresh_rate : 0);
            if ((elastori__r)it > fresh) m->sp.waste += (elastori__r)it - fresh;
            if (m->sp.waste > m->sp.refresh_cost) m->sp.refresh = 1;
            return total;
        }
        if (!elastori__sparse_refactor(m)) return total;
        total += (it = elastori__kkt_solve(m, b, s, tol));
    }
    if (lower_eps && elastori__kkt_stalled(m, tol)) total += (it = elastori__kkt_lower_eps(m, b, s, tol));
    if (elastori__kkt_stalled(m, tol)) {
        m->sp.floor = m->sp.last_ratio;
        m->sp.floor_eps = elastori__kkt_eps(m);
    }
    if (it > 1 && m->sp.last_ratio > 0 && m->sp.last_ratio < 1)
        m->sp.fresh_rate = ELASTORI_LOG(m->sp.last_ratio) / (elastori__r)(it - 1); /* the first step sets the scale */
    if (it <= ELASTORI__EASY_STEPS && m->sp.eps > 0 && m->sp.eps < elastori__kkt_top_eps(m) && !elastori__singular_drag(m)) {
        m->sp.eps *= 100; /* for the next refresh */
        if (!(m->sp.eps < ELASTORI__KKT_EPS)) m->sp.eps = 0;
    } else if (ELASTORI__SLOW_RULE && !m->sp.slow && it > 2 && m->sp.fresh && !elastori__kkt_stalled(m, tol) &&
               m->sp.fresh_rate > ELASTORI_LOG((elastori__r)ELASTORI__SLOW_RATE) && !(elastori__kkt_eps(m) < ELASTORI__KKT_EPS)) {
        m->sp.slow = 1;
        m->sp.eps = elastori__kkt_top_eps(m);
        m->sp.refresh = 1;
    }
    return total;
}

/* sp.t = rhs + C dz (rhs in full rows); returns its norm, how much of rhs the step dz leaves. */
static elastori__r elastori__step_residual(elastori_model *m, const elastori__r *rhs, const elastori__r *dz) {
    int i, mr = elastori__full_rows(m);
    elastori__apply_C(m, dz, m->sp.t);
    for (i = 0; i < mr; ++i) m->sp.t[i] += rhs[i];
    return elastori__vnorm(m->sp.t, mr);
}

/* |C^T (C dz + rhs)|: how well dz solves the least-squares problem (rhs in full rows). */
static elastori__r elastori__normal_residual(elastori_model *m, const elastori__r *rhs, const elastori__r *dz) {
    (void)elastori__step_residual(m, rhs, dz);
    elastori__apply_CT(m, m->sp.t, m->sp.g);
    return elastori__vnorm(m->sp.g, m->n);
}

/* d = (I - C+ C) d0: the unknown part of K0 [d; y] = [d0; 0]. */
static void elastori__sparse_project(elastori_model *m, const elastori__r *d0, elastori__r *d, elastori__r tol, elastori_info *info) {
    int it;
    memset(m->sp.rhs, 0, (size_t)m->sp.N * sizeof(elastori__r));
    memcpy(m->sp.rhs, d0, (size_t)m->n * sizeof(elastori__r));
    it = elastori__kkt_solve_kept(m, m->sp.rhs, m->sp.s, tol, 1); /* C d0 is in the range of C */
    if (info) info->refinements += it;
    memcpy(d, m->sp.s, (size_t)m->n * sizeof(elastori__r));
}

/* A proof that rows contradict each other which does not rest on the step's accuracy. On an
   inconsistent right-hand side the refinement's row part grows along the null space of C^T
   (its update tends to -r_u / eps, r_u the part of r no step can remove), so its active rows u
   satisfy C^T u ~ 0, and for every step z, |r + C z| >= (|u.r| - |C^T u| |z|) / |u|. Returns
   that bound over |r| for steps up to 10 |dz| (0 if it proves nothing), the better of two
   certificates: the refinement's last update (sp.y) and the row part of the last solve with
   the factor (sp.s: the refinement's, or after polishing the Tikhonov step's, q = (C C^T +
   eps I)^-1 (r + C dz), as dominated by the null-space part). Either can be the cleaner: on
   the 27 contradicting-anchor variants in float the second proved 0.68 where the first proved
   nothing (after a change of rounding order in the solves). It is what lets float label a
   contradiction: there the step itself carries ~1e-2 of rounding (eps = 1e-5 makes K_eps's
   condition 1e5), while u is the large, accurate part of the solve. */
static elastori__r elastori__certificate_bound(elastori_model *m, const elastori__r *rows, const elastori__r *full, elastori__r zn,
                                               elastori__r rn) {
    int mr = elastori__full_rows(m), i;
    elastori__r *u = m->sp.rhs, un, ur = 0, cu, lb;
    for (i = 0; i < mr; ++i) {
        u[i] = elastori__row_active(m, i) ? rows[i] : 0;
        ur += u[i] * full[i];
    }
    un = elastori__vnorm(u, mr);
    if (!(un > 0)) return 0;
    elastori__apply_CT(m, u, m->sp.g);
    cu = elastori__vnorm(m->sp.g, m->n);
    lb = (ELASTORI_FABS(ur) - cu * 10 * zn) / (un * rn);
    return lb > 0 && elastori__finite(lb) ? lb : 0;
}

static elastori__r elastori__sparse_contradiction_share(elastori_model *m, const elastori__r *full, const elastori__r *dz) {
    int n = m->n;
    elastori__r zn = elastori__vnorm(dz, n), rn = elastori__vnorm(full, elastori__full_rows(m)), a, b;
    if (!(rn > 0)) return 0;
    a = elastori__certificate_bound(m, m->sp.y + n, full, zn, rn);
    b = elastori__certificate_bound(m, m->sp.s + n, full, zn, rn);
    return a > b ? a : b;
}

/* Every hinge, creases included, within sin lim of flat (or of flat-folded). */
static int elastori__near_flat(const elastori_model *m, elastori__r lim) {
    int h;
    for (h = 0; h < m->nh; ++h)
        if (ELASTORI_FABS(ELASTORI_SIN(elastori__fold_angle(m->z, m->hinge[h].v, 0))) > lim) return 0;
    return 1;
}

/* A drag whose frame starts with every hinge within ELASTORI__FLAT_SIN of flat takes the flat
   filter below in each of its correction's steps (one decision a frame: the frame's steps make
   one rank decision). Only then: on a folded sheet the smallest well-resolved singular values
   are of the order of sqrt(eps) and the filter would trim them too (and the sparse back-end
   would no longer agree with the dense one). Double only: float's rungs (1e-5, 1e-7) allow a
   decision at 3e-3 only, which measured no gain. Folds (elastori_actuate) and the public
   solves do not take it. */
#ifdef ELASTORI_FLOAT
#define ELASTORI__FLAT_FILTER 0
#else
#define ELASTORI__FLAT_FILTER 1
#endif
#define ELASTORI__FLAT_SIN 0.1f
static int elastori__flat_filter_wanted(const elastori_model *m) {
    return ELASTORI__FLAT_FILTER && m->solver == ELASTORI_SOLVER_SPARSE && elastori__near_flat(m, ELASTORI__FLAT_SIN);
}

/* The rank decision of a flat sheet's steps. Refinement resolves a component of C's singular
   value sigma at a rate of eps / (sigma^2 + eps) a step: one with sigma^2 below eps it leaves
   part done, a little more each step. A flat sheet has a hundred and more such values (its
   flexes), so each Newton step moves the state along them by amounts no equation asked for,
   and a few frames later the state has no clean rank left and Newton stalls where the dense
   back-end converges in three iterations (bench/HISTORY-2026-12-25.md). Removing the step's
   part along the near-null space, dz -= eps (C^T C + eps I)^-1 dz (the unknown part of
   K_eps^-1 [dz; 0], one solve with the kept factor), is the rank decision at sqrt(eps) that
   the dense back-end makes at rank_tolerance. Where the filtered step would leave more than
   ELASTORI__FILTER_LEFT of |r|, the step needs some of those directions: eps goes down a rung
   (a finer decision) and the step is solved again, but not to the bottom rung, where no step
   is filtered: the near-null part a step needs there is the approach to a singular root along
   its null direction, which Newton needs whole. on is |r + C dz| of the dz given; returns that
   of the dz left. */
#define ELASTORI__FILTER_LEFT 1e-2f
static elastori__r elastori__sparse_flat_filter(elastori_model *m, const elastori__r *full, elastori__r *dz, elastori__r on,
                                                elastori__r tol, elastori_info *info) {
    int n = m->n, mr = elastori__full_rows(m), i, it;
    elastori__r *kept = m->sp.save, rn = elastori__vnorm(full, mr);
    while (elastori__kkt_eps(m) > 10 * ELASTORI__KKT_EPS_MIN) {
        elastori__r onf;
        memset(m->sp.rhs, 0, (size_t)m->sp.N * sizeof(elastori__r));
        memcpy(m->sp.rhs, dz, (size_t)n * sizeof(elastori__r));
        elastori__ldl_solve(m, m->sp.rhs, m->sp.b); /* not in sp.s: its row part is the contradiction certificate */
        for (i = 0; i < n; ++i) kept[i] = dz[i] - m->sp.b[i];
        onf = elastori__step_residual(m, full, kept);
        if (info) info->refinements++;
        ELASTORI__TRACE(("    flat filter: |r + C dz| / |r| %.3e filtered, %.3e whole, eps %.1e\n", (double)(onf / rn),
                         (double)(on / rn), (double)elastori__kkt_eps(m)));
        if (onf <= ELASTORI__FILTER_LEFT * rn) {
            memcpy(dz, kept, (size_t)n * sizeof(elastori__r));
            return onf;
        }
        if (!(elastori__kkt_eps(m) * (elastori__r)1e-2 > 10 * ELASTORI__KKT_EPS_MIN)) break;
        m->sp.eps = elastori__kkt_eps(m) * (elastori__r)1e-2;
        if (!elastori__sparse_refactor(m)) break;
        memset(m->sp.rhs, 0, (size_t)n * sizeof(elastori__r));
        for (i = 0; i < mr; ++i) m->sp.rhs[n + i] = -full[i];
        it = elastori__kkt_solve(m, m->sp.rhs, m->sp.s, tol);
        if (info) info->refinements += it;
        memcpy(dz, m->sp.s, (size_t)n * sizeof(elastori__r));
        on = elastori__step_residual(m, full, dz);
    }
    return on;
}

/* dz = -C+ rhs (rhs in the compact row order): the unknown part of K0 [dz; y] = [0; -rhs],
   to a relative accuracy tol (a Newton step's forcing term). Returns |rhs + C dz| / |rhs|. */
static elastori__r elastori__sparse_min_norm(elastori_model *m, elastori__r *rhs, elastori__r *dz, elastori__r tol, elastori__r ls_tol,
                                             elastori_info *info) {
    int n = m->n, mr = elastori__full_rows(m), i, it;
    elastori__r *full = m->sp.full, *Cdz = m->sp.t, rn, on;
    (void)ls_tol; /* the least-squares accuracy follows from tol (the normal equations' test below) */
    elastori__rows_to_full(m, rhs, full);
    memset(m->sp.rhs, 0, (size_t)n * sizeof(elastori__r));
    for (i = 0; i < mr; ++i) m->sp.rhs[n + i] = -full[i];
    it = elastori__kkt_solve_kept(m, m->sp.rhs, m->sp.s, tol, 0);
    if (info) info->refinements += it;
    memcpy(dz, m->sp.s, (size_t)n * sizeof(elastori__r));
    if (m->sp.fresh && elastori__kkt_stalled(m, tol) && elastori__kkt_eps(m) > ELASTORI__KKT_EPS_MIN) {
        /* Stalled with a fresh factor: near a singular state (a smaller eps helps), or rows that
           contradict each other (a smaller eps only adds rounding). Keep the step that solves
           the least-squares problem better, and the factor that made it. */
        elastori__r eps0 = m->sp.eps, g0 = elastori__normal_residual(m, full, dz);
        memcpy(m->sp.save, dz, (size_t)n * sizeof(elastori__r));
        it = elastori__kkt_lower_eps(m, m->sp.rhs, m->sp.s, tol);
        if (info) info->refinements += it;
        memcpy(dz, m->sp.s, (size_t)n * sizeof(elastori__r));
        if (!(elastori__normal_residual(m, full, dz) < g0)) {
            memcpy(dz, m->sp.save, (size_t)n * sizeof(elastori__r));
            m->sp.eps = eps0;
            elastori__sparse_refactor(m);
        }
    }
    rn = elastori__vnorm(full, mr);
    if (!m->sp.fresh) {
        /* a stale factor that leaves most of the residual unexplained: refresh before the caller
           takes the step for a contradiction */
        if (elastori__step_residual(m, full, dz) > (elastori__r)0.5 * rn && elastori__sparse_refactor(m)) {
            it = elastori__kkt_solve(m, m->sp.rhs, m->sp.s, tol);
            if (info) info->refinements += it;
            memcpy(dz, m->sp.s, (size_t)n * sizeof(elastori__r));
        }
    }
    for (it = 0;; ++it) {
        on = elastori__step_residual(m, full, dz); /* r + C dz in Cdz */
        /* An inconsistent right-hand side (contradicting constraints) leaves rounding from the
           refinement's growing row part in dz. Polish with iterated Tikhonov steps, which keep
           no row part: p = (C^T C + eps I)^-1 C^T (-(r + C dz)), from K_eps [p; q] = [0; -(r + C dz)]. */
        if (!(on > (tol > 1e3 * ELASTORI__EPS ? tol : 1e3 * ELASTORI__EPS) * rn) || it >= 4) break;
        memset(m->sp.rhs, 0, (size_t)n * sizeof(elastori__r));
        for (i = 0; i < mr; ++i) m->sp.rhs[n + i] = -Cdz[i];
        elastori__ldl_solve(m, m->sp.rhs, m->sp.s);
        for (i = 0; i < n; ++i) dz[i] += m->sp.s[i];
        if (info) info->refinements++;
    }
    if (m->flat_drag) on = elastori__sparse_flat_filter(m, full, dz, on, tol, info);
    /* trustworthy when dz satisfies the normal equations C^T (C dz + r) = 0 (consistent or
       not) to about sqrt(tol) of |C^T r| */
    {
        elastori__r g = elastori__normal_residual(m, full, dz), g0;
        elastori__apply_CT(m, full, m->sp.g);
        g0 = elastori__vnorm(m->sp.g, n);
        m->solve_stalled = g > ELASTORI_SQRT(elastori__kkt_tol(tol)) * g0;
    }
    m->proven_share = m->solve_stalled ? elastori__sparse_contradiction_share(m, full, dz) : 0;
    return rn > 0 ? on / rn : 0;
}

/* ---------------------------------------------------------------------------------------- */
/* Stability: the energy's curvature on the constraint set (dense back-end)                  */
/*   A state is stable when the Hessian H of the Lagrangian (-dF/dx, the exact blocks) is     */
/*   positive on the directions that keep the constraints to first order (lengths, anchors,  */
/*   rigid hinges, and the supports held where they are). Its negative directions are those  */
/*   of S = H + kappa J^T J, J the constraints' Jacobian, for kappa far above H's scale, and   */
/*   by Sylvester's law they are the negative pivots of any symmetric factorization of S:     */
/*   LDL^T with Bunch-Kaufman pivoting. Zero-energy motions (rigid ones) leave pivots at the  */
/*   rounding level, which count as zero.                                                     */
/* ---------------------------------------------------------------------------------------- */

/* kappa over H's largest diagonal entry (double: 1e4, float: 1e2, so that kappa's rounding
   stays below the curvatures it must tell apart), and the pivots that count as zero: 1e3
   rounding units of kappa */
#ifdef ELASTORI_FLOAT
#define ELASTORI__STIFF_CONSTRAINTS 1e2f
#else
#define ELASTORI__STIFF_CONSTRAINTS 1e4
#endif

/* Adds kappa g g^T to S (ld rows) over the coordinates idx[0 .. cnt) with weights g. */
static void elastori__add_outer(elastori__r *S, size_t ld, const int *idx, const elastori__r *g, int cnt, elastori__r kappa) {
    int i, j;
    for (i = 0; i < cnt; ++i)
        for (j = 0; j < cnt; ++j) S[(size_t)idx[i] * ld + (size_t)idx[j]] += kappa * g[i] * g[j];
}

/* A free sheet's rigid motions (three translations, three rotations about the centroid) keep
   every length and angle: S has zeros there that rounding would give either sign. S +=
   kappa R R^T, R their orthonormal basis, moves them to kappa and leaves S on the other
   directions of the constraint set as it was (H R = 0 at an equilibrium). Scratch: six of the
   stepping loop's vectors (each of at least 3 nv entries), free once a frame has ended. */
static void elastori__pin_rigid_motions(elastori_model *m, elastori__r *A, elastori__r kappa) {
    size_t ld = (size_t)3 * (size_t)m->nv;
    elastori__r c[3] = {0, 0, 0}, *R[6];
    int u, k, a, b, i, j, nv = m->nv;
    for (u = 0; u < nv; ++u) for (k = 0; k < 3; ++k) c[k] += m->z[3 * u + k] / (elastori__r)nv;
    R[0] = m->dz; R[1] = m->z_trial; R[2] = m->d0; R[3] = m->r_trial; R[4] = m->r; R[5] = m->z_backup;
    for (a = 0; a < 6; ++a) {
        for (u = 0; u < nv; ++u) {
            elastori__r d[3], w[3] = {0, 0, 0}, rot[3];
            for (k = 0; k < 3; ++k) d[k] = m->z[3 * u + k] - c[k];
            if (a < 3) { R[a][3 * u] = R[a][3 * u + 1] = R[a][3 * u + 2] = 0; R[a][3 * u + a] = 1; continue; }
            w[a - 3] = 1;
            elastori__cross(rot, w, d);
            for (k = 0; k < 3; ++k) R[a][3 * u + k] = rot[k];
        }
        for (b = 0; b < a; ++b) { /* Gram-Schmidt */
            elastori__r dp = elastori__dotn(R[a], R[b], (int)ld);
            for (i = 0; i < (int)ld; ++i) R[a][i] -= dp * R[b][i];
        }
        {
            elastori__r nr = elastori__vnorm(R[a], (int)ld);
            for (i = 0; i < (int)ld; ++i) R[a][i] = nr > 0 ? R[a][i] / nr : 0; /* a collinear sheet has fewer rotations */
        }
    }
    for (i = 0; i < (int)ld; ++i)
        for (j = 0; j < (int)ld; ++j) {
            elastori__r sum = 0;
            for (a = 0; a < 6; ++a) sum += R[a][i] * R[a][j];
            A[(size_t)i * ld + (size_t)j] += kappa * sum;
        }
}

/* S = H + kappa J^T J at the current state, 3 nv x 3 nv, row-major in A; returns kappa,
   ELASTORI__STIFF_CONSTRAINTS times H's largest diagonal entry (at least the scale). */
static elastori__r elastori__stiffened_hessian(elastori_model *m, elastori__r *A) {
    size_t ld = (size_t)3 * (size_t)m->nv;
    int u, p, k, l, e, i, idx[12];
    elastori__r g[12], kappa = m->scale;
    elastori__jacobian_blocks(m, m->z);
    memset(A, 0, ld * ld * sizeof(elastori__r));
    for (u = 0; u < m->nv; ++u)
        for (p = m->nb_start[u]; p < m->nb_start[u + 1]; ++p)
            for (k = 0; k < 3; ++k)
                for (l = 0; l < 3; ++l) A[(size_t)(3 * u + k) * ld + (size_t)(3 * m->nb[p] + l)] = -elastori__block_entry(m, p, k, l);
    for (i = 0; i < 3 * m->nv; ++i)
        if (ELASTORI_FABS(A[(size_t)i * ld + (size_t)i]) > kappa) kappa = ELASTORI_FABS(A[(size_t)i * ld + (size_t)i]);
    kappa *= ELASTORI__STIFF_CONSTRAINTS;
    for (e = 0; e < m->ne; ++e) {
        elastori__r lv[3];
        elastori__length_gradient(m, e, lv);
        for (k = 0; k < 3; ++k) {
            idx[k] = 3 * m->edge_v[2 * e] + k; g[k] = -lv[k];
            idx[3 + k] = 3 * m->edge_v[2 * e + 1] + k; g[3 + k] = lv[k];
        }
        elastori__add_outer(A, ld, idx, g, 6, kappa);
    }
    for (u = 0; u < m->nv; ++u)
        if (m->support[u] || m->anchor_of[u] >= 0)
            for (k = 0; k < 3; ++k) A[(size_t)(3 * u + k) * ld + (size_t)(3 * u + k)] += kappa;
    for (i = 0; i < m->nrigid; ++i) {
        const int *hv = m->hinge[m->rigid[i]].v;
        for (p = 0; p < 4; ++p) for (k = 0; k < 3; ++k) idx[3 * p + k] = 3 * hv[p] + k;
        elastori__add_outer(A, ld, idx, m->gvec + 12 * i, 12, kappa);
    }
    if (m->nsupports == 0 && m->nanchors == 0) elastori__pin_rigid_motions(m, A, kappa);
    return kappa;
}

static void elastori__swap_symmetric(elastori__r *A, size_t ld, int n, int a, int b) {
    int j;
    for (j = 0; j < n; ++j) {
        elastori__r t = A[(size_t)a * ld + (size_t)j];
        A[(size_t)a * ld + (size_t)j] = A[(size_t)b * ld + (size_t)j];
        A[(size_t)b * ld + (size_t)j] = t;
    }
    for (j = 0; j < n; ++j) {
        elastori__r t = A[(size_t)j * ld + (size_t)a];
        A[(size_t)j * ld + (size_t)a] = A[(size_t)j * ld + (size_t)b];
        A[(size_t)j * ld + (size_t)b] = t;
    }
}

/* The negative pivots of a Bunch-Kaufman LDL^T of the symmetric n x n matrix A (overwritten);
   pivots (or 2x2 eigenvalues) of magnitude at most zero_tol count as zero. */
static int elastori__negative_pivots(elastori__r *A, int n, elastori__r zero_tol) {
    const elastori__r alpha = (elastori__r)0.6403882032022076; /* (1 + sqrt(17)) / 8 */
    size_t ld = (size_t)n;
    int k = 0, neg = 0, i, j;
    while (k < n) {
        elastori__r akk = ELASTORI_FABS(A[(size_t)k * ld + (size_t)k]), colmax = 0, rowmax = 0;
        int imax = k, step = 1, kp = k;
        for (i = k + 1; i < n; ++i)
            if (ELASTORI_FABS(A[(size_t)i * ld + (size_t)k]) > colmax) {
                colmax = ELASTORI_FABS(A[(size_t)i * ld + (size_t)k]);
                imax = i;
            }
        if (!(akk > 0 || colmax > 0)) { ++k; continue; } /* a zero column: a zero pivot */
        if (akk < alpha * colmax) {
            for (j = k; j < n; ++j)
                if (j != imax && ELASTORI_FABS(A[(size_t)imax * ld + (size_t)j]) > rowmax)
                    rowmax = ELASTORI_FABS(A[(size_t)imax * ld + (size_t)j]);
            if (akk * rowmax >= alpha * colmax * colmax) kp = k;
            else if (ELASTORI_FABS(A[(size_t)imax * ld + (size_t)imax]) >= alpha * rowmax) kp = imax;
            else { kp = imax; step = 2; }
        }
        if (step == 1) {
            elastori__r d;
            if (kp != k) elastori__swap_symmetric(A, ld, n, k, kp);
            d = A[(size_t)k * ld + (size_t)k];
            if (d < -zero_tol) neg++;
            if (d != 0)
                for (i = k + 1; i < n; ++i) {
                    elastori__r li = A[(size_t)i * ld + (size_t)k] / d;
                    if (li != 0) for (j = k + 1; j < n; ++j) A[(size_t)i * ld + (size_t)j] -= li * A[(size_t)k * ld + (size_t)j];
                }
        } else {
            elastori__r a, b, c, det, tr, disc, e1, e2;
            if (kp != k + 1) elastori__swap_symmetric(A, ld, n, k + 1, kp);
            a = A[(size_t)k * ld + (size_t)k]; b = A[(size_t)(k + 1) * ld + (size_t)k]; c = A[(size_t)(k + 1) * ld + (size_t)(k + 1)];
            det = a * c - b * b; tr = a + c; disc = ELASTORI_SQRT((a - c) * (a - c) + 4 * b * b);
            e1 = (tr + disc) / 2; e2 = (tr - disc) / 2;
            neg += (e1 < -zero_tol) + (e2 < -zero_tol);
            for (i = k + 2; i < n; ++i) {
                elastori__r x = A[(size_t)i * ld + (size_t)k], y = A[(size_t)i * ld + (size_t)(k + 1)];
                elastori__r l1 = (c * x - b * y) / det, l2 = (a * y - b * x) / det; /* [x y] D^-1 */
                for (j = k + 2; j < n; ++j)
                    A[(size_t)i * ld + (size_t)j] -= l1 * A[(size_t)k * ld + (size_t)j] + l2 * A[(size_t)(k + 1) * ld + (size_t)j];
            }
        }
        k += step;
    }
    return neg;
}

/* Every hinge at 0 or 180 degrees: a flat or flat-folded sheet, where the lengths constrain
   the out-of-plane motion at second order only and J^T J cannot tell stable from unstable. */
static int elastori__is_planar(const elastori_model *m) {
    int h;
    for (h = 0; h < m->nh; ++h)
        if (ELASTORI_FABS(ELASTORI_SIN(elastori__fold_angle(m->z, m->hinge[h].v, m->rho[h]))) > (elastori__r)1e-6) return 0;
    return 1;
}

/* Directions of negative curvature at the current state, or -1 when the sheet is planar
   (elastori__is_planar). */
static int elastori__dense_negative_curvature(elastori_model *m) {
    elastori__r kappa;
    if (elastori__is_planar(m)) return -1;
    kappa = elastori__stiffened_hessian(m, m->qr.CT); /* CT is scratch: every solve factors C anew */
    return elastori__negative_pivots(m->qr.CT, 3 * m->nv, 1e3f * ELASTORI__EPS * kappa);
}

/* Holds coordinate k of vertex u in S (its row and column become the identity's). */
static void elastori__vchol_hold(elastori_model *m, int u, int k) {
    elastori__r *S = m->vc.S;
    int p, l;
    for (p = m->nb_start[u]; p < m->nb_start[u + 1]; ++p) {
        elastori__r *t = S + 9 * elastori__block_index(m, m->nb[p], u);
        for (l = 0; l < 3; ++l) { S[9 * p + 3 * k + l] = 0; t[3 * l + k] = 0; }
    }
    S[9 * m->nb_start[u] + 4 * k] = 1;
}

static int elastori__largest_axis(const elastori__r *v) {
    int k = ELASTORI_FABS(v[0]) >= ELASTORI_FABS(v[1]) ? 0 : 1;
    return ELASTORI_FABS(v[2]) > ELASTORI_FABS(v[k]) ? 2 : k;
}

/* A free sheet's rigid motions, zeros of S that rounding would give either sign, taken out by
   holding six coordinates of the largest triangle (a, b, c): a's three, the two of b off the
   largest axis of b - a (the rotations but the one about ab), the one of c along the largest
   axis of the normal (that one). At an equilibrium a rigid motion does not change the energy's
   second variation, so S's inertia on the rest is the manifold's. */
static void elastori__vchol_hold_rigid_motions(elastori_model *m) {
    elastori__r best = -1, e[3], f[3], nrm[3];
    int t, t0 = 0, k, a, b, c;
    for (t = 0; t < m->nt; ++t) {
        const int *v = m->tri + 3 * t;
        elastori__sub(e, m->z + 3 * v[1], m->z + 3 * v[0]);
        elastori__sub(f, m->z + 3 * v[2], m->z + 3 * v[0]);
        elastori__cross(nrm, e, f);
        if (elastori__norm3(nrm) > best) { best = elastori__norm3(nrm); t0 = t; }
    }
    a = m->tri[3 * t0]; b = m->tri[3 * t0 + 1]; c = m->tri[3 * t0 + 2];
    elastori__sub(e, m->z + 3 * b, m->z + 3 * a);
    elastori__sub(f, m->z + 3 * c, m->z + 3 * a);
    elastori__cross(nrm, e, f);
    for (k = 0; k < 3; ++k) elastori__vchol_hold(m, a, k);
    for (k = 0; k < 3; ++k) if (k != elastori__largest_axis(e)) elastori__vchol_hold(m, b, k);
    elastori__vchol_hold(m, c, elastori__largest_axis(nrm));
}

/* The dense count's, from the inertia of the energy's S (elastori__vchol_assemble) with the
   bars and rigid hinges as stiff as the dense count makes them (the penalty's negative
   eigenvalues are then those of the energy on the constraint set). -1 where S is not built,
   while bars are soft, or at a planar state. */
static int elastori__sparse_negative_curvature(elastori_model *m) {
    elastori__r kappa = m->scale;
    int u, k;
    if (!elastori__vchol_usable(m) || m->soft > 0 || elastori__is_planar(m)) return -1;
    elastori__jacobian_blocks(m, m->z);
    for (u = 0; u < m->nv; ++u)
        for (k = 0; k < 3; ++k)
            if (!m->support[u] && ELASTORI_FABS(elastori__block_entry(m, m->nb_start[u], k, k)) > kappa)
                kappa = ELASTORI_FABS(elastori__block_entry(m, m->nb_start[u], k, k));
    kappa *= ELASTORI__STIFF_CONSTRAINTS;
    elastori__vchol_assemble(m, 1 / kappa, 0);
    if (m->nsupports == 0) elastori__vchol_hold_rigid_motions(m);
    m->factor_count++;
    return elastori__vchol_negative_pivots(m, (elastori__r)1e3 * ELASTORI__EPS * kappa);
}

/* ---------------------------------------------------------------------------------------- */
/* Residual norms in the units of elastori_info                                              */
/* ---------------------------------------------------------------------------------------- */

static void elastori__measure(const elastori_model *m, const elastori__r *r, elastori_info *info) {
    int nf = m->nv - m->nsupports, i, row = 0;
    elastori__r eq = 0, len = 0, anc = 0, rig = 0;
    const elastori__r *x = m->z;
    for (i = 0; i < nf; ++i, row += 3) {
        elastori__r f = elastori__norm3(r + row) / m->scale;
        if (!(f <= eq)) eq = f;
    }
    for (i = 0; i < m->ne; ++i, ++row) {
        elastori__r dv[3], dl;
        elastori__sub(dv, x + 3 * m->edge_v[2 * i + 1], x + 3 * m->edge_v[2 * i]);
        dl = ELASTORI_FABS(elastori__norm3(dv) - m->l0[i]);
        if (!(dl <= len)) len = dl;
    }
    for (i = 0; i < m->nanchors; ++i, row += 3) {
        elastori__r a = elastori__norm3(r + row);
        if (!(a <= anc)) anc = a;
    }
    for (i = 0; i < m->nrigid; ++i, ++row) {
        elastori__r a = ELASTORI_FABS(r[row]);
        if (!(a <= rig)) rig = a;
    }
    info->equilibrium_residual = eq;
    info->length_residual = len;
    info->anchor_residual = anc;
    info->rigid_residual = rig;
}

/* a residual above sqrt(tolerance): too large to be rounding */
static int elastori__stuck_far(const elastori_info *info, elastori__r tol) {
    elastori__r far = ELASTORI_SQRT(tol);
    return info->equilibrium_residual > far || info->length_residual > far || info->anchor_residual > far || info->rigid_residual > far;
}

/* The rounding floor of the equilibrium rows (units of elastori_info), the larger of two: 16
   eps times the largest sum over a vertex of the magnitudes of its bar and hinge forces (the
   rounding of their sum: slivers, where a hinge's force grows as 1 / height, put it above the
   tolerance), and 2 eps |(dF_u / dx_v) x_v| (2-norm over the neighbours v and their
   coordinates, the largest over the rows): the stored positions are rounded to eps / 2 of
   their distance from the centroid, independently, so the residual of the best stored state
   is about (eps / 2) / sqrt(3) times that norm at a row, and at most four times it over
   thousands of rows (in float a Miura 64x64, a hundred edges across, stops there). The
   Jacobian's blocks are those of the last factorization. z_trial is its scratch. */
static elastori__r elastori__force_floor(elastori_model *m) {
    elastori__r *F = m->z_trial, big = 0;
    const elastori__r *w = m->z + 3 * m->nv;
    int e, i, j, u;
    memset(F, 0, (size_t)m->nv * sizeof(elastori__r));
    for (e = 0; e < m->ne; ++e) {
        elastori__r dv[3], f;
        elastori__sub(dv, m->z + 3 * m->edge_v[2 * e + 1], m->z + 3 * m->edge_v[2 * e]);
        f = ELASTORI_FABS(w[e]) * elastori__norm3(dv);
        F[m->edge_v[2 * e]] += f; F[m->edge_v[2 * e + 1]] += f;
    }
    for (i = 0; i < m->nactive + m->nrigid; ++i) {
        int h = i < m->nactive ? m->active[i] : m->rigid[i - m->nactive];
        const elastori__hinge *hg = &m->hinge[h];
        elastori__r g[12], M;
        if (i < m->nactive) M = m->scale * (m->edge_k[hg->edge] / m->kref) * hg->c * (m->rho[h] - m->edge_rest[hg->edge]);
        else M = m->z[3 * m->nv + m->ne + i - m->nactive];
        elastori__hinge_derivatives(m->z, hg->v, g, NULL);
        for (j = 0; j < 4; ++j) F[hg->v[j]] += ELASTORI_FABS(M) * elastori__norm3(g + 3 * j);
    }
    for (u = 0; u < m->nv; ++u) if (!m->support[u] && F[u] > big) big = F[u];
    big *= 16;
    for (u = 0; u < m->nv; ++u) {
        int p, k, l;
        if (m->support[u]) continue;
        for (k = 0; k < 3; ++k) {
            elastori__r row = 0, t;
            for (p = m->nb_start[u]; p < m->nb_start[u + 1]; ++p)
                for (l = 0; l < 3; ++l) { t = elastori__block_entry(m, p, k, l) * m->z[3 * m->nb[p] + l]; row += t * t; }
            row = 2 * ELASTORI_SQRT(row);
            if (row > big) big = row;
        }
    }
    return ELASTORI__EPS * big / m->scale;
}

/* Every residual at most tol; the equilibrium one may instead be at most its rounding floor
   (checked only when it is within 1e4 tol: a residual far above that is not rounding). */
/* A correction that ended short of equilibrium without a verdict on the model: a limit
   reached or no step that helps (another method may still get there). */
static int elastori__unfinished(elastori_status st) {
    return st == ELASTORI_STATUS_MAX_NEWTON || st == ELASTORI_STATUS_MAX_ITERATIONS || st == ELASTORI_STATUS_TIME_LIMIT ||
           st == ELASTORI_STATUS_STALLED;
}

static int elastori__converged(elastori_model *m, const elastori_info *info, elastori__r tol) {
    if (!(info->length_residual <= tol && info->anchor_residual <= tol && info->rigid_residual <= tol)) return 0;
    if (info->equilibrium_residual <= tol) return 1;
    return info->equilibrium_residual <= 1e4f * tol && info->equilibrium_residual <= elastori__force_floor(m);
}

/* ---------------------------------------------------------------------------------------- */
/* The back-end seam                                                                         */
/*   The stepping loop asks a back-end for four things: factor C at a state, project a drag  */
/*   onto C's null space, take a minimum-norm step, and (where it can) reveal the rank and   */
/*   count the energy's negative curvature. Each back-end answers through one table; nothing */
/*   after this section tests which back-end a model has.                                    */
/* ---------------------------------------------------------------------------------------- */

/* The lowest rank tolerance the dense back-end uses (the rank ladder's floor): below it R_kk
   is rounding. */
#define ELASTORI__RANK_TOL_FLOOR (1e3 * ELASTORI__EPS)

/* Dense back-end, before a contradiction is reported: the rows of C at z scaled to unit norm
   and the residual with them, factored at the rank ladder's floor. Rows that really contradict
   each other (two anchors and the edge between them) stay dependent under any row scaling; rows
   that only looked dependent because others are orders of magnitude larger (a sliver's hinge
   rows scale as 1 / height^2) do not. Only the label depends on it: the step is not changed
   (the factor is: the next iteration factors again). */
static int elastori__dense_contradiction_holds(elastori_model *m, elastori__r share) {
    int rows = elastori__rows(m), j, i;
    size_t ld = (size_t)m->n;
    elastori__jacobian_blocks(m, m->z);
    elastori__dense_from_blocks(m, m->qr.CT, m->qr.perm);
    for (j = 0; j < rows; ++j) {
        elastori__r *col = m->qr.CT + (size_t)j * ld, nrm = elastori__vnorm(col, m->n), sc = nrm > 0 ? 1 / nrm : 1;
        for (i = 0; i < m->n; ++i) col[i] *= sc;
        m->r_trial[j] = m->r[j] * sc;
    }
    m->factor_count++;
    elastori__qr_factor(m, rows, ELASTORI__RANK_TOL_FLOOR);
    return elastori__dense_min_norm(m, m->r_trial, m->z_trial) > share; /* scratch: the step m->dz is kept */
}

/* The dense rank decision (|R_kk| <= rank_tolerance |R_00|) can discard rows that are only
   badly scaled (a sliver's hinge makes its rows 1 / height^2 larger than the others): the
   residual left in them then looks like a contradiction. Before a step is taken for one, C is
   factored again with the tolerance a hundred times lower, down to 1e3 machine epsilon; rows that
   really contradict each other (structurally dependent, as two anchors and the edge between
   them) stay unexplained at every tolerance. Returns the new share left unexplained. */
static elastori__r elastori__dense_rank_ladder(elastori_model *m, const elastori_settings *s, elastori__r incons, elastori_info *info) {
    elastori__r tol = s->rank_tolerance, floor_tol = ELASTORI__RANK_TOL_FLOOR;
    int rows = elastori__rows(m), full = rows < m->n ? rows : m->n;
    while (incons > (elastori__r)0.5 && elastori__stuck_far(info, s->tolerance) && m->qr.rank < full && tol > floor_tol) {
        tol = tol * (elastori__r)1e-2 > floor_tol ? tol * (elastori__r)1e-2 : floor_tol;
        m->factor_count++;
        info->rank = elastori__dense_factor_at(m, m->z, tol);
        info->nullity = m->n - info->rank;
        memcpy(m->r_trial, m->r, (size_t)rows * sizeof(elastori__r));
        incons = elastori__dense_min_norm(m, m->r_trial, m->dz);
    }
    return incons;
}

typedef struct elastori__backend {
    /* evaluates C at z and factors it as the back-end needs: the rank (dense), -1 (not
       revealed) or -2 (the factorization failed) */
    int (*factor)(elastori_model *m, const elastori__r *z, elastori__r rank_tol);
    /* d = (I - C+ C) d0, to a relative accuracy tol (Krylov steps and refinements into info) */
    void (*project)(elastori_model *m, const elastori__r *d0, elastori__r *d, elastori__r tol, elastori_info *info);
    /* dz = -C+ rhs to a relative accuracy tol, ls_tol the least-squares test's on inconsistent
       rows; returns |rhs + C dz| / |rhs|, sets solve_stalled and proven_share */
    elastori__r (*min_norm)(elastori_model *m, elastori__r *rhs, elastori__r *dz, elastori__r tol, elastori__r ls_tol,
                            elastori_info *info);
    int (*rank)(elastori_model *m, const elastori__r *z, elastori__r rank_tol); /* NULL: not revealed */
    /* a second look at a share left unexplained before a contradiction is reported: a
       refined share, and whether the contradiction holds (NULL: the share is final) */
    elastori__r (*recheck_share)(elastori_model *m, const elastori_settings *s, elastori__r incons, elastori_info *info);
    int (*contradiction_holds)(elastori_model *m, elastori__r share);
    int (*negative_curvature)(elastori_model *m); /* NULL: cannot count; -1: cannot tell at this state */
    elastori_status short_solve; /* an inaccurate solve that does not pay: STALLED, or the Krylov budget spent */
} elastori__backend;

static int elastori__dense_factor(elastori_model *m, const elastori__r *z, elastori__r rank_tol) {
    m->factor_count++;
    return elastori__dense_factor_at(m, z, rank_tol);
}
static void elastori__dense_project_step(elastori_model *m, const elastori__r *d0, elastori__r *d, elastori__r tol, elastori_info *info) {
    (void)tol; (void)info; /* exact with the factor */
    elastori__dense_project(m, d0, d);
}
static elastori__r elastori__dense_min_norm_step(elastori_model *m, elastori__r *rhs, elastori__r *dz, elastori__r tol, elastori__r ls_tol,
                                                 elastori_info *info) {
    (void)tol; (void)ls_tol; (void)info;
    return elastori__dense_min_norm(m, rhs, dz);
}

static int elastori__sparse_rank_at(elastori_model *m, const elastori__r *z, elastori__r rank_tol) {
    return elastori__sparse_rank(m, z, rank_tol, m->sp.t, m->sp.s, m->sp.full);
}

static int elastori__cg_factor(elastori_model *m, const elastori__r *z, elastori__r rank_tol) {
    (void)rank_tol;
    elastori__jacobian_blocks(m, z);
    elastori__cg_row_scaling(m);
    return -1;
}
static void elastori__cg_project_step(elastori_model *m, const elastori__r *d0, elastori__r *d, elastori__r tol, elastori_info *info) {
    int it = elastori__cg_project(m, d0, d, tol, m->cg.iterations_cap);
    if (info) info->refinements += it;
}
static elastori__r elastori__cg_min_norm(elastori_model *m, elastori__r *rhs, elastori__r *dz, elastori__r tol, elastori__r ls_tol,
                                         elastori_info *info) {
    int it;
    elastori__r inc = elastori__cg_lsqr(m, rhs, dz, tol, ls_tol, m->cg.iterations_cap, &it);
    if (info) info->refinements += it;
    m->solve_stalled = it >= m->cg.iterations_cap || elastori__out_of_time(m);
    return inc;
}

/* indexed by elastori_solver (AUTO is resolved when the model is made) */
static const elastori__backend elastori__backends[4] = {
    {NULL, NULL, NULL, NULL, NULL, NULL, NULL, ELASTORI_STATUS_STALLED},
    {elastori__dense_factor, elastori__dense_project_step, elastori__dense_min_norm_step, elastori__dense_factor_at,
     elastori__dense_rank_ladder, elastori__dense_contradiction_holds, elastori__dense_negative_curvature, ELASTORI_STATUS_STALLED},
    {elastori__sparse_factor, elastori__sparse_project, elastori__sparse_min_norm, elastori__sparse_rank_at, NULL, NULL,
     elastori__sparse_negative_curvature, ELASTORI_STATUS_STALLED},
    {elastori__cg_factor, elastori__cg_project_step, elastori__cg_min_norm, NULL, NULL, NULL, NULL, ELASTORI_STATUS_MAX_ITERATIONS},
};

static const elastori__backend *elastori__backend_of(const elastori_model *m) { return &elastori__backends[m->solver]; }

static int elastori__factor(elastori_model *m, const elastori__r *z, elastori__r rank_tol) {
    return elastori__backend_of(m)->factor(m, z, rank_tol);
}

static void elastori__project(elastori_model *m, const elastori__r *d0, elastori__r *d, elastori__r tol, elastori_info *info) {
    elastori__backend_of(m)->project(m, d0, d, tol, info);
}

static elastori__r elastori__min_norm(elastori_model *m, elastori__r *rhs, elastori__r *dz, elastori__r tol, elastori__r ls_tol,
                                      elastori_info *info) {
    m->solve_stalled = 0;
    m->proven_share = 0;
    return elastori__backend_of(m)->min_norm(m, rhs, dz, tol, ls_tol, info);
}

/* Directions of negative curvature of the energy on the constraint set at the current state:
   0 stable, -1 unknown (the back-end cannot count, or cannot tell at this state). */
static int elastori__negative_curvature(elastori_model *m) {
    int i;
    /* every spring at rest: E = 0 is the energy's least value, a stable state whatever
       self-stress the force densities carry (their second-order terms would say otherwise);
       this needs no factor, so every back-end can tell */
    for (i = 0; i < m->nactive; ++i) {
        const elastori__hinge *hg = &m->hinge[m->active[i]];
        if (ELASTORI_FABS(m->rho[m->active[i]] - m->edge_rest[hg->edge]) > ELASTORI_SQRT(ELASTORI__EPS)) break;
    }
    if (i == m->nactive) return 0;
    return elastori__backend_of(m)->negative_curvature ? elastori__backend_of(m)->negative_curvature(m) : -1;
}

/* ---------------------------------------------------------------------------------------- */
/* The per-frame loop: drag, project (eq. 17), correct (minimum-norm Newton-Raphson)          */
/* ---------------------------------------------------------------------------------------- */

/* Rescales the stored force densities and moments when the force-density scale changes, so
   the physical state is unchanged. */
static void elastori__apply_scale(elastori_model *m, elastori__r s) {
    int i;
    if (s == m->scale) return;
    for (i = 3 * m->nv; i < m->n; ++i) m->z[i] *= s / m->scale;
    m->scale = s;
    elastori__drop_kept_factor(m);
}

/* d0: dragged vertices move toward their targets by at most max_step (anchored ones do not). */
static elastori__r elastori__drag_vector(const elastori_model *m, elastori__r max_step, elastori__r *d0) {
    int v, k;
    memset(d0, 0, (size_t)m->n * sizeof(elastori__r));
    for (v = 0; v < m->nv; ++v) {
        elastori__r dv[3], len;
        if (!m->dragged[v] || m->anchor_of[v] >= 0) continue;
        elastori__sub(dv, m->drag_p + 3 * v, m->z + 3 * v);
        len = elastori__norm3(dv);
        for (k = 0; k < 3; ++k) d0[3 * v + k] = len > max_step ? dv[k] * (max_step / len) : dv[k];
    }
    return elastori__vnorm(d0, m->n);
}

/* Length t of the step along the projected drag d: the t minimizing |t d_D - d0_D| over the
   dragged coordinates D is |d|^2 / |d_D|^2 (because d0 vanishes off D and d = P d0 with P an
   orthogonal projector, d0 . d = |d|^2). Capped at 100 and so that no vertex moves further than
   max_step. */
static elastori__r elastori__drag_step_length(const elastori_model *m, const elastori__r *d, elastori__r max_step) {
    elastori__r all = 0, on = 0, big = 0, t;
    int v, k;
    for (v = 0; v < m->nv; ++v) {
        elastori__r s = 0;
        for (k = 0; k < 3; ++k) s += d[3 * v + k] * d[3 * v + k];
        if (m->dragged[v] && m->anchor_of[v] < 0) on += s;
        if (s > big) big = s;
    }
    for (v = 0; v < m->n; ++v) all += d[v] * d[v];
    if (!(on > 0)) return 1;
    t = all / on;
    if (t > 100) t = 100;
    big = ELASTORI_SQRT(big);
    if (t * big > max_step) t = max_step / big;
    return t < 1 ? 1 : t;
}

static void elastori__accept_angles(elastori_model *m) {
    int i;
    for (i = 0; i < m->nactive + m->nrigid; ++i) {
        int h = i < m->nactive ? m->active[i] : m->rigid[i - m->nactive];
        m->rho[h] = elastori__fold_angle(m->z, m->hinge[h].v, m->rho[h]);
    }
}

/* The constraints contradict each other when the residual stays far above the tolerance and
   the least-squares step leaves unexplained more than half of it where the correction stopped
   (at_exit), or all but a thousandth of it at any iteration. That share is measured when the
   linear solve reached its own tolerance; an inaccurate solve proves nothing (STALLED
   then) unless the sparse back-end proved a lower bound from its row part (proven_share).
   A proven bound underestimates the share: at an exit a tenth suffices (a tenth of a residual
   above sqrt(tolerance) is no rounding; stuck feasible scenes prove 0, contradicting anchors
   0.44-0.88 in float, measured). */
#define ELASTORI__PROVEN_SHARE 0.1
static int elastori__contradiction(elastori_model *m, elastori__r incons, int at_exit, const elastori_info *info,
                                   const elastori_settings *s) {
    elastori__r share = at_exit ? (elastori__r)0.5 : (elastori__r)0.999;
    if (!elastori__stuck_far(info, s->tolerance)) return 0;
    if (m->solve_stalled) return m->proven_share > (at_exit ? (elastori__r)ELASTORI__PROVEN_SHARE : share);
    return incons > share && (!elastori__backend_of(m)->contradiction_holds || elastori__backend_of(m)->contradiction_holds(m, share));
}

/* Inexact Newton: the step's linear solve need only be accurate enough that its error (about
   eta times the residual) stays a tenth below the tolerance; the quadratic convergence is kept
   and a stale factor or a Krylov method stops many steps earlier on the first iterations. At
   most 1e-2, at least linear_tolerance. (A looser eta, of the order of the residual, as far
   from the solution the quadratic term allows, was tried: 15% fewer refinement steps, but the
   step's error along the null space moved the frames' states 6e-8 off the minimum-norm path
   the dense back-end follows.) */
static elastori__r elastori__newton_forcing(const elastori_info *info, const elastori_settings *s) {
    elastori__r worst = info->equilibrium_residual, eta;
    if (info->length_residual > worst) worst = info->length_residual;
    if (info->anchor_residual > worst) worst = info->anchor_residual;
    if (info->rigid_residual > worst) worst = info->rigid_residual;
    eta = worst > 0 ? (elastori__r)0.1 * s->tolerance / worst : 0;
    if (!(eta < (elastori__r)1e-2)) eta = (elastori__r)1e-2;
    return eta > s->linear_tolerance ? eta : s->linear_tolerance;
}

/* Steps that cut |r| to a quarter before the doubled step is tried (below). One in double
   (flat-sheet drags: 3 Newton iterations a frame instead of 4 with two); two in float, whose
   rounding makes one ratio weak evidence (with one, a flat Miura 10x10 drag built with
   -march=native ended a frame on a state whose equilibrium, 6.9e-5, only the rounding floor's
   test accepted, where two reach 2.2e-6). */
#ifdef ELASTORI_FLOAT
#define ELASTORI__QUARTERS 2
#else
#define ELASTORI__QUARTERS 1
#endif

/* Newton-Raphson with minimum-norm least-squares steps and a backtracking safeguard.
   Returns the status; iterations and factorizations are added to info. */
static elastori_status elastori__correct(elastori_model *m, const elastori_settings *s, elastori_info *info) {
    elastori__r *F = m->d0; /* scratch of >= 3 nv: the drag vector is not needed any more */
    int it, rows = elastori__rows(m), n = m->n, quarter = 0;
    elastori__r rnorm, incons = 0, ratio;
    m->took_doubled = 0;
    elastori__residual_at(m, m->z, m->r, F);
    for (it = 0;; ++it) {
        elastori__r trial_norm = 0, t = 1;
        int tries, i;
        if (!elastori__all_finite(m->r, rows)) return ELASTORI_STATUS_NON_FINITE;
        elastori__measure(m, m->r, info);
        if (elastori__converged(m, info, s->tolerance)) return ELASTORI_STATUS_CONVERGED;
        if (elastori__out_of_time(m)) return ELASTORI_STATUS_TIME_LIMIT;
        /* contradicting constraints leave a residual far above the tolerance; a tiny one that
           will not go away is the rounding floor of a nearly singular C (a flat sheet) */
        if (it >= s->max_newton)
            return elastori__contradiction(m, incons, 1, info, s) ? ELASTORI_STATUS_INFEASIBLE : ELASTORI_STATUS_MAX_NEWTON;
        rnorm = elastori__vnorm(m->r, rows);
        info->rank = elastori__factor(m, m->z, s->rank_tolerance);
        if (info->rank == -2) return ELASTORI_STATUS_NON_FINITE;
        info->nullity = info->rank >= 0 ? n - info->rank : -1;
        info->newton_iterations++;
        memcpy(m->r_trial, m->r, (size_t)rows * sizeof(elastori__r));
        incons = elastori__min_norm(m, m->r_trial, m->dz, elastori__newton_forcing(info, s), s->linear_tolerance, info);
        if (elastori__backend_of(m)->recheck_share) incons = elastori__backend_of(m)->recheck_share(m, s, incons, info);
        ELASTORI__TRACE(("  newton %d: |r| %.3e eq %.2e len %.2e, incons %.3e, eps %.1e, refinements so far %d, stalled %d\n", it,
                         (double)rnorm, (double)info->equilibrium_residual, (double)info->length_residual, (double)incons,
                         (double)elastori__kkt_eps(m), info->refinements, m->solve_stalled));
        if (!elastori__all_finite(m->dz, n)) return ELASTORI_STATUS_NON_FINITE;
        /* the residual is (almost) orthogonal to the range of C: a least-squares stationary
           point, not a solution. The constraints contradict each other. */
        if (elastori__contradiction(m, incons, 0, info, s)) return ELASTORI_STATUS_INFEASIBLE;
        if (quarter >= ELASTORI__QUARTERS) {
            /* Newton at a singular root (below): the doubled step removes the halving error
               along the null direction; kept only if it beats the plain step */
            elastori__r plain;
            for (i = 0; i < n; ++i) m->z_trial[i] = m->z[i] + m->dz[i];
            elastori__residual_at(m, m->z_trial, m->r_trial, F);
            plain = elastori__vnorm(m->r_trial, rows);
            for (i = 0; i < n; ++i) m->z_trial[i] = m->z[i] + 2 * m->dz[i];
            elastori__residual_at(m, m->z_trial, m->r_trial, F);
            trial_norm = elastori__vnorm(m->r_trial, rows);
            ELASTORI__TRACE(("    doubled step: %.3e against %.3e\n", (double)trial_norm, (double)plain));
            if (trial_norm < plain && trial_norm < rnorm) t = 2;
        }
        for (tries = 0; t < 2 && tries < 12; ++tries, t /= 2) {
            for (i = 0; i < n; ++i) m->z_trial[i] = m->z[i] + t * m->dz[i];
            elastori__residual_at(m, m->z_trial, m->r_trial, F);
            trial_norm = elastori__vnorm(m->r_trial, rows);
            if (trial_norm == trial_norm && trial_norm < rnorm) break;
        }
        if (!(trial_norm < rnorm)) {
            /* no decrease along the Newton direction: rounding floor or a contradiction */
            return elastori__contradiction(m, incons, 1, info, s) ? ELASTORI_STATUS_INFEASIBLE : ELASTORI_STATUS_STALLED;
        }
        /* an inaccurate solve (stalled refinement or Krylov budget) is not minimum-norm: its
           step may carry a large null-space part, so it is taken only when it pays well */
        if (m->solve_stalled && !(trial_norm < (elastori__r)0.5 * rnorm)) {
            if (elastori__contradiction(m, incons, 1, info, s)) return ELASTORI_STATUS_INFEASIBLE;
            return elastori__backend_of(m)->short_solve;
        }
        /* full steps that cut the residual to a quarter: Newton at a singular root (C singular
           at the solution, as on a sheet that stays flat in places), where the error along the
           null direction halves each step and |r| goes as its square. After ELASTORI__QUARTERS
           of them in a row the next step tries the doubled step. */
        ratio = trial_norm / rnorm;
        quarter = t == 1 && ratio > (elastori__r)0.15 && ratio < (elastori__r)0.35 ? quarter + 1 : 0;
        m->took_doubled |= t == 2;
        memcpy(m->z, m->z_trial, (size_t)n * sizeof(elastori__r));
        memcpy(m->r, m->r_trial, (size_t)rows * sizeof(elastori__r));
        elastori__accept_angles(m);
    }
}

/* Each bad field is named with its value and the range it must lie in (0 means the default). */
static elastori_result elastori__check_settings(elastori_model *m, const elastori_settings *s) {
    struct { const char *name; elastori__r v, hi; } reals[6];
    struct { const char *name; int v, hi; } ints[3];
    int i;
    if (!s) return ELASTORI_OK;
    reals[0].name = "tolerance"; reals[0].v = s->tolerance; reals[0].hi = 1;
    reals[1].name = "max_step"; reals[1].v = s->max_step; reals[1].hi = 1e30f;
    reals[2].name = "force_density_scale"; reals[2].v = s->force_density_scale; reals[2].hi = 1e30f;
    reals[3].name = "rank_tolerance"; reals[3].v = s->rank_tolerance; reals[3].hi = 1;
    reals[4].name = "linear_tolerance"; reals[4].v = s->linear_tolerance; reals[4].hi = 1;
    reals[5].name = "time_budget"; reals[5].v = s->time_budget; reals[5].hi = 1e30f;
    ints[0].name = "max_newton"; ints[0].v = s->max_newton; ints[0].hi = 0x7fffffff;
    ints[1].name = "max_iterations"; ints[1].v = s->max_iterations; ints[1].hi = 0x7fffffff;
    ints[2].name = "sub_steps"; ints[2].v = s->sub_steps; ints[2].hi = 100000;
    for (i = 0; i < 6; ++i)
        if (!elastori__finite(reals[i].v) || reals[i].v < 0 || !(reals[i].v < reals[i].hi))
            return elastori__model_fail(m, ELASTORI_ERROR_INVALID_ARGUMENT,
                                        "settings.%s = %g: must be finite, >= 0 and < %g (0: the default)", reals[i].name,
                                        (double)reals[i].v, (double)reals[i].hi);
    for (i = 0; i < 3; ++i)
        if (ints[i].v < 0 || ints[i].v > ints[i].hi)
            return elastori__model_fail(m, ELASTORI_ERROR_INVALID_ARGUMENT, "settings.%s = %d: must be in [0, %d] (0: the default)",
                                        ints[i].name, ints[i].v, ints[i].hi);
    return ELASTORI_OK;
}

/* One sub-step: (with drag) the drag's share of this sub-step projected (eq. 17) and the step
   t d taken, then the correction. */
static elastori_status elastori__try_equilibrated(elastori_model *m, const elastori_settings *s, elastori_info *info);
static elastori_status elastori__drag_and_correct(elastori_model *m, const elastori_settings *s, int drag, elastori_info *info) {
    int n = m->n, i;
    elastori__r share = s->max_step / (elastori__r)s->sub_steps;
    elastori__r dnorm = drag ? elastori__drag_vector(m, share, m->d0) : 0;
    int flat = elastori__flat_filter_wanted(m); /* decided where the frame starts */
    if (dnorm > 0) {
        elastori__r t;
        info->rank = elastori__factor(m, m->z, s->rank_tolerance);
        info->nullity = info->rank >= 0 ? n - info->rank : -1;
        if (info->rank == -2) return ELASTORI_STATUS_NON_FINITE;
        elastori__project(m, m->d0, m->dz, s->linear_tolerance, info);
        t = s->plain_projection ? 1 : elastori__drag_step_length(m, m->dz, share);
        for (i = 0; i < n; ++i) m->z[i] += t * m->dz[i];
        info->drag_applied += dnorm;
        info->drag_projected += t * elastori__vnorm(m->dz, n);
        elastori__accept_angles(m);
    }
    if (!elastori__all_finite(m->z, n)) return ELASTORI_STATUS_NON_FINITE;
    {
        elastori_status st, st2;
        m->flat_drag = flat;
        st = elastori__correct(m, s, info);
        m->flat_drag = 0;
        m->singular_drag = m->took_doubled;
        if (!elastori__unfinished(st) || !m->fs || m->clock) return st;
        st2 = elastori__try_equilibrated(m, s, info);
        if (st2 == ELASTORI_STATUS_CONVERGED || st2 == ELASTORI_STATUS_NON_FINITE) return st2;
        elastori__residual_at(m, m->z, m->r, m->d0); /* its state, put back; the correction's reason stands */
        elastori__measure(m, m->r, info);
        return st;
    }
}

ELASTORI_DEF elastori_result elastori_step(elastori_model *m, const elastori_settings *settings, elastori_info *info) {
    elastori_settings s;
    elastori_info local;
    int sub, n, factors0, far_start = 0, far_end;
    elastori_result res;
    if (!m) return ELASTORI_ERROR_INVALID_ARGUMENT;
    if (!info) info = &local;
    memset(info, 0, sizeof *info);
    info->negative_curvature = -1;
    res = elastori__check_settings(m, settings);
    if (res != ELASTORI_OK) return res;
    s = elastori__settings(settings);
    n = m->n;
    elastori__apply_scale(m, s.force_density_scale);
    m->cg.iterations_cap = s.max_iterations;
    m->clock = s.time_budget > 0 ? s.clock : NULL;
    m->clock_user = s.clock_user;
    if (m->clock) m->deadline = m->clock(m->clock_user) + (double)s.time_budget;
    memcpy(m->z_backup, m->z, (size_t)n * sizeof(elastori__r));
    factors0 = m->factor_count;
    info->status = ELASTORI_STATUS_CONVERGED;
    for (sub = 0; sub < s.sub_steps && info->status != ELASTORI_STATUS_NON_FINITE; ++sub) {
        /* a state far from equilibrium (an earlier frame spent its budget there) is corrected
           before it is dragged further: drags never pile up on a state that is running away */
        int drag = 1;
        elastori__residual_at(m, m->z, m->r, m->d0);
        if (elastori__all_finite(m->r, elastori__rows(m))) {
            elastori__measure(m, m->r, info);
            drag = !elastori__stuck_far(info, s.tolerance);
        }
        if (sub == 0) far_start = !drag;
        info->status = elastori__drag_and_correct(m, &s, drag, info);
    }
    /* A frame that started near equilibrium and got stuck far from it (above sqrt(tolerance):
       no Newton step helped, or the sparse or dense solves were too inaccurate to take one) is
       undone too: a drag it cannot follow leaves the last good state, not a state running away
       (float, Miura 64x64: the first dragged frame ended at 6e4 and no later frame recovered).
       Not when a limit was reached (max_newton, max_iterations, time_budget): the next frame
       goes on from there. The stuck exits leave info measured at the state they stop in. */
    far_end = info->status == ELASTORI_STATUS_STALLED && !far_start && elastori__stuck_far(info, s.tolerance);
    if (info->status == ELASTORI_STATUS_NON_FINITE || far_end) {
        /* undo the frame: the caller keeps the last good state */
        memcpy(m->z, m->z_backup, (size_t)n * sizeof(elastori__r));
        elastori__accept_angles(m);
        elastori__drop_kept_factor(m);
        if (far_end) {
            elastori__residual_at(m, m->z, m->r, m->d0);
            elastori__measure(m, m->r, info);
            info->status = ELASTORI_STATUS_UNDONE;
        }
    }
    if (s.stability && info->status == ELASTORI_STATUS_CONVERGED) info->negative_curvature = elastori__negative_curvature(m);
    info->factorizations = m->factor_count - factors0;
    m->clock = NULL;
    return ELASTORI_OK;
}

ELASTORI_DEF elastori_result elastori_evaluate(elastori_model *m, const elastori_settings *settings, elastori_info *info) {
    elastori_settings s;
    elastori_result res;
    if (!m || !info) return ELASTORI_ERROR_INVALID_ARGUMENT;
    res = elastori__check_settings(m, settings);
    if (res != ELASTORI_OK) return res;
    s = elastori__settings(settings);
    memset(info, 0, sizeof *info);
    info->negative_curvature = -1;
    elastori__apply_scale(m, s.force_density_scale);
    elastori__residual_at(m, m->z, m->r, m->d0);
    if (!elastori__all_finite(m->r, elastori__rows(m))) { info->status = ELASTORI_STATUS_NON_FINITE; return ELASTORI_OK; }
    elastori__measure(m, m->r, info);
    info->status = elastori__converged(m, info, s.tolerance) ? ELASTORI_STATUS_CONVERGED : ELASTORI_STATUS_MAX_NEWTON;
    return ELASTORI_OK;
}

ELASTORI_DEF elastori_result elastori_rank(elastori_model *m, const elastori_settings *settings, int *rank, int *nullity) {
    elastori_settings s;
    int r;
    if (!m) return ELASTORI_ERROR_INVALID_ARGUMENT;
    if (elastori__check_settings(m, settings) != ELASTORI_OK) return ELASTORI_ERROR_INVALID_ARGUMENT;
    s = elastori__settings(settings);
    elastori__apply_scale(m, s.force_density_scale);
    if (!elastori__backend_of(m)->rank)
        return elastori__model_fail(m, ELASTORI_ERROR_INVALID_ARGUMENT, "rank: the matrix-free back-end does not reveal the rank");
    r = elastori__backend_of(m)->rank(m, m->z, s.rank_tolerance);
    if (r < 0) return elastori__model_fail(m, ELASTORI_ERROR_NON_FINITE, "rank: the factorization of C at the current state failed");
    if (rank) *rank = r;
    if (nullity) *nullity = m->n - r;
    return ELASTORI_OK;
}

ELASTORI_DEF elastori_result elastori_stability(elastori_model *m, const elastori_settings *settings, int *negative) {
    elastori_settings s;
    elastori_result res;
    if (!m || !negative)
        return m ? elastori__model_fail(m, ELASTORI_ERROR_INVALID_ARGUMENT, "stability: negative is NULL")
                 : ELASTORI_ERROR_INVALID_ARGUMENT;
    res = elastori__check_settings(m, settings);
    if (res != ELASTORI_OK) return res;
    s = elastori__settings(settings);
    elastori__apply_scale(m, s.force_density_scale);
    if (!elastori__backend_of(m)->negative_curvature)
        return elastori__model_fail(m, ELASTORI_ERROR_INVALID_ARGUMENT,
                                    "stability: the matrix-free back-end does not count the negative curvature");
    *negative = elastori__negative_curvature(m);
    return ELASTORI_OK;
}

/* ---------------------------------------------------------------------------------------- */
/* Folding to targets: continuation in the rest angles                                       */
/* ---------------------------------------------------------------------------------------- */

static void elastori__set_rest_fraction(elastori_model *m, const elastori__r *target_deg, const unsigned char *has, elastori__r pct) {
    int e;
    for (e = 0; e < m->ne; ++e)
        if ((!has || has[e]) && m->edge_kind[e] != ELASTORI_EDGE_BOUNDARY) m->edge_rest[e] = target_deg[e] * pct / 100 / ELASTORI__DEG;
}

/* Folding is energy descent, not Newton on the equations. The equilibrium equations are the
   stationarity conditions of the bending energy E under the length constraints g_e = (|d|^2 -
   l0^2) / 2 = 0, the force densities their multipliers. At a flat sheet C is rank deficient and
   the out-of-plane motion is constrained at second order only: Newton on |r| stalls there (no
   step decreases it), while E still has a direction of descent.
   So a fold first solves the bar-and-hinge model of stiff bars: the length rows become g / l0 -
   w / kappa = 0 (the force density of a bar of stiffness kappa l0), whose equations are the
   stationarity of Phi = E + sum kappa g^2 / (2 l0); C of that model is C with -1/kappa on the
   (length row, force density) entries, and its Newton step is the penalty method's. Phi is a
   merit the step must lower; the Hessian block is shifted by delta I (the proximal step of
   min Phi + delta/2 |x - x_k|^2), delta growing tenfold on a rejected step (towards a gradient
   step, which always descends) and shrinking fourfold on a full one, down to 0 (Newton's step,
   quadratic). kappa then grows tenfold a stage, each stage starting from the last one's
   equilibrium; after each stage from ELASTORI__KAPPA_EXACT on, the exact model (1/kappa = 0) is
   tried with the frames' minimum-norm Newton iteration from a state O(1/kappa) away from its
   solution. (A step that Newton on the exact model finishes by itself skips all this.) */

/* Phi = E + sum kappa g^2 / (2 l0) + kappa/2 |anchor and rigid rows|^2 at z, r its residual with
   soft = 1/kappa (internal units; the length rows of r are g / l0 - soft w). */
static elastori__r elastori__soft_energy(const elastori_model *m, const elastori__r *z, const elastori__r *r) {
    int i, row = 3 * (m->nv - m->nsupports), rows = elastori__rows(m);
    elastori__r E = m->scale * elastori__energy_at(m, z), bars = 0, rest = 0;
    for (i = 0; i < m->ne; ++i) {
        elastori__r gl = r[row + i] + m->soft * z[3 * m->nv + i]; /* g / l0 */
        bars += gl * gl * m->l0[i];
    }
    for (i = row + m->ne; i < rows; ++i) rest += r[i] * r[i];
    return E + (bars + rest) / (2 * m->soft);
}

/* the largest equilibrium and length rows of r, in the units of elastori_info */
static elastori__r elastori__soft_residual(const elastori_model *m, const elastori__r *r) {
    int i, rows = elastori__rows(m), nf = 3 * (m->nv - m->nsupports);
    elastori__r big = 0;
    for (i = 0; i < rows; ++i) {
        elastori__r v = ELASTORI_FABS(r[i]) / (i < nf ? m->scale : 1);
        if (!(v <= big)) big = v;
    }
    return big;
}

#define ELASTORI__DESCENT_STEPS 60 /* descent steps per stage before the continuation step is halved */
#define ELASTORI__PROX_START 1e-2f /* delta of a descent's first step, in units of the force-density scale */
#define ELASTORI__PROX_FLOOR 1e-8f /* below this (same units) delta is 0: Newton's step */
#define ELASTORI__KAPPA_FIRST 1e2f /* the first stage's bar stiffness, in units of the force-density scale */
/* the last soft stage's, and the first after which the exact model is tried (float: kappa's
   rounding, eps kappa, must stay far below the bending forces) */
#ifdef ELASTORI_FLOAT
#define ELASTORI__KAPPA_LAST 1e4f
#define ELASTORI__KAPPA_EXACT 1e3f
#else
#define ELASTORI__KAPPA_LAST 1e8
#define ELASTORI__KAPPA_EXACT 1e4
#endif

/* Minimizes Phi at the current soft (> 0) from the current state to a stationary point (the
   largest residual row at most tol), in at most budget steps. m->prox_next carries delta from one
   call to the next. */
static elastori_status elastori__descend_soft(elastori_model *m, const elastori_settings *s, elastori__r tol, int budget,
                                              elastori_info *info) {
    elastori__r *F = m->d0;
    int it, rows = elastori__rows(m), n = m->n, i;
    for (it = 0;; ++it) {
        elastori__r phi0, trial = 0, t = 1, res;
        int tries, accepted = 0;
        elastori__residual_at(m, m->z, m->r, F); /* (the matrix-free solves use r as scratch) */
        if (!elastori__all_finite(m->r, rows)) return ELASTORI_STATUS_NON_FINITE;
        res = elastori__soft_residual(m, m->r);
        if (res <= tol) return ELASTORI_STATUS_CONVERGED;
        if (it >= budget) return ELASTORI_STATUS_STALLED;
        phi0 = elastori__soft_energy(m, m->z, m->r);
        m->prox = m->prox_next;
        if (elastori__vchol_usable(m)) {
            elastori__jacobian_blocks(m, m->z);
            info->rank = -1;
            if (elastori__energy_step(m, m->r, m->dz, elastori__newton_forcing(info, s), elastori__rigid_shift(m), info) < 0) {
                /* S is not positive definite: a direction of negative curvature; shift further */
                m->prox = 0;
                m->prox_next = m->prox_next > 0 ? m->prox_next * 10 : ELASTORI__PROX_START * m->scale;
                if (m->prox_next > (elastori__r)1e12 * m->scale) return ELASTORI_STATUS_STALLED;
                continue;
            }
        } else {
            info->rank = elastori__factor(m, m->z, ELASTORI__RANK_TOL_FLOOR);
            if (info->rank != -2) {
                memcpy(m->r_trial, m->r, (size_t)rows * sizeof(elastori__r));
                elastori__min_norm(m, m->r_trial, m->dz, elastori__newton_forcing(info, s), s->linear_tolerance, info);
            }
        }
        m->prox = 0;
        elastori__drop_kept_factor(m); /* it is of the shifted C */
        info->newton_iterations++;
        if (info->rank == -2 || !elastori__all_finite(m->dz, n)) return ELASTORI_STATUS_NON_FINITE;
        for (tries = 0; tries < 4; ++tries, t /= 2) {
            for (i = 0; i < n; ++i) m->z_trial[i] = m->z[i] + t * m->dz[i];
            elastori__residual_at(m, m->z_trial, m->r_trial, F);
            trial = elastori__soft_energy(m, m->z_trial, m->r_trial);
            if (trial < phi0 || (trial == phi0 && elastori__soft_residual(m, m->r_trial) < res)) { accepted = 1; break; }
        }
        ELASTORI__TRACE(("  soft %.1e it %d delta %.3g res %.3e phi %.9e -> %.9e tries %d%s\n", (double)m->soft, it, (double)m->prox_next,
                         (double)res, (double)phi0, (double)trial, tries, accepted ? "" : " REJECT"));
        if (!accepted) {
            m->prox_next = m->prox_next > 0 ? m->prox_next * 10 : ELASTORI__PROX_START * m->scale;
            if (m->prox_next > (elastori__r)1e12 * m->scale) return ELASTORI_STATUS_STALLED; /* no descent at all */
            continue;
        }
        memcpy(m->z, m->z_trial, (size_t)n * sizeof(elastori__r));
        elastori__accept_angles(m);
        if (tries == 0) {
            m->prox_next /= 4;
            if (m->prox_next < ELASTORI__PROX_FLOOR * m->scale) m->prox_next = 0;
        }
    }
}

/* The supports without an anchor are free vertices during the soft stages (minimizing Phi over
   them leaves them without reaction: an equilibrium of the model with them as supports too). */
static void elastori__release_supports(elastori_model *m, int release) {
    int u;
    for (u = 0; u < m->nv; ++u) {
        if (release) m->freed[u] = (unsigned char)(m->support[u] && m->anchor_of[u] < 0);
        if (m->freed[u]) { m->support[u] = (unsigned char)!release; m->nsupports += release ? -1 : 1; elastori__drop_kept_factor(m); }
    }
}

/* Newton on the exact model from the current state (with its supports); when it neither
   converges nor overflows, the state it started from is put back. */
static elastori_status elastori__try_exact(elastori_model *m, const elastori_settings *s, elastori_info *info) {
    size_t bytes = (size_t)m->n * sizeof(elastori__r);
    elastori_status st;
    memcpy(m->z_backup, m->z, bytes);
    m->soft = 0;
    elastori__drop_kept_factor(m);
    st = elastori__correct(m, s, info);
    if (st != ELASTORI_STATUS_CONVERGED && st != ELASTORI_STATUS_NON_FINITE) {
        memcpy(m->z, m->z_backup, bytes);
        elastori__accept_angles(m);
    }
    return st;
}

/* Newton on the exact model through the energy's Cholesky (elastori__energy_step), from a
   state near an equilibrium, backtracking on |r|. Where S is not positive definite the energy
   curves down along the constraints (not yet near a stable equilibrium): the step is shifted
   (delta I on -A, growing tenfold until the factor exists). CONVERGED, NON_FINITE, or
   STALLED with the state it started from put back. */
#define ELASTORI__ENERGY_NEWTON_STEPS 30
static elastori_status elastori__energy_newton(elastori_model *m, const elastori_settings *s, elastori_info *info) {
    size_t bytes = (size_t)m->n * sizeof(elastori__r);
    int it, i, rows, n = m->n, damped = 0;
    elastori__r *F = m->d0, last_shift = m->newton_shift;
    m->soft = 0;
    elastori__drop_kept_factor(m);
    rows = elastori__rows(m);
    memcpy(m->z_backup, m->z, bytes);
    for (it = 0; it <= ELASTORI__ENERGY_NEWTON_STEPS; ++it) {
        elastori__r rn, shift = last_shift / 10, t = 1;
        int tries;
        elastori__residual_at(m, m->z, m->r, F);
        if (!elastori__all_finite(m->r, rows)) return ELASTORI_STATUS_NON_FINITE;
        elastori__measure(m, m->r, info);
        if (elastori__converged(m, info, s->tolerance)) return ELASTORI_STATUS_CONVERGED;
        if (it == ELASTORI__ENERGY_NEWTON_STEPS) break;
        rn = elastori__vnorm(m->r, rows);
        for (;;) {
            elastori__r ratio;
            m->prox = shift;
            elastori__jacobian_blocks(m, m->z);
            ratio = elastori__energy_step(m, m->r, m->dz, elastori__newton_forcing(info, s), elastori__rigid_shift(m), info);
            m->prox = 0;
            if (ratio >= 0) break;
            shift = shift > 0 ? shift * 10 : (elastori__r)1e-6 * m->scale;
            if (shift > (elastori__r)1e6 * m->scale) { it = ELASTORI__ENERGY_NEWTON_STEPS; break; }
        }
        last_shift = shift < (elastori__r)1e-6 * m->scale ? 0 : shift; /* the next step tries a tenth of it first */
        if (it == 0) m->newton_shift = last_shift;
        if (it == ELASTORI__ENERGY_NEWTON_STEPS) break;
        info->newton_iterations++;
        for (tries = 0; tries < 8; ++tries, t /= 2) {
            for (i = 0; i < n; ++i) m->z_trial[i] = m->z[i] + t * m->dz[i];
            elastori__residual_at(m, m->z_trial, m->r_trial, F);
            if (elastori__vnorm(m->r_trial, rows) < (1 - (elastori__r)1e-4 * t) * rn) break;
        }
        ELASTORI__TRACE(("  energy newton %d: |r| %.3e, t %.3g, shift %.3g\n", it, (double)rn, (double)t, (double)shift));
        if (tries == 8) break;
        if (tries > 0 && ++damped >= 3) break; /* too far for Newton: the next stage starts closer */
        memcpy(m->z, m->z_trial, bytes);
        elastori__accept_angles(m);
    }
    memcpy(m->z, m->z_backup, bytes);
    elastori__accept_angles(m);
    return ELASTORI_STATUS_STALLED;
}

/* Newton on the exact model for a fold's step: the energy's where it applies. */
static elastori_status elastori__try_exact_fold(elastori_model *m, const elastori_settings *s, elastori_info *info) {
    return elastori__vchol_usable(m) ? elastori__energy_newton(m, s, info) : elastori__try_exact(m, s, info);
}

static int elastori__is_flat(const elastori_model *m) {
    int i;
    for (i = 0; i < m->nactive + m->nrigid; ++i)
        if (ELASTORI_FABS(m->rho[i < m->nactive ? m->active[i] : m->rigid[i - m->nactive]]) > (elastori__r)1e-6) return 0;
    return 1;
}

/* ---------------------------------------------------------------------------------------- */
/* Folding off the flat sheet: the second-order start                                        */
/* ---------------------------------------------------------------------------------------- */

/* At a flat sheet the lengths constrain the out-of-plane motion at second order only: Newton
   from the flat state has no direction to go, and a first-order guess leaves an error as
   large as the step. Expanding the equations in the size s of the step (positions p + s y n +
   s^2 u, u in the plane and n its normal; force densities w0 + O(s); rest angles s theta):
     in-plane equilibrium, O(1):      R^T w0 = 0          w0 a self-stress of the flat bars
     out-of-plane equilibrium, O(s):  Omega(w0) y + scale B^T K (B y - theta) = 0
     lengths, O(s^2):                 R u + q(y) = 0,      q_e = (y_v - y_u)^2 / (2 l0_e)
   with R the in-plane rigidity matrix (rows d_e / l0_e), B the hinges' angle gradients along
   n, K their stiffnesses k c / kref and Omega(w) the stress matrix of w. The lengths can be
   solved for u exactly when N^T q(y) = 0 for a basis N of the self-stresses (null(R^T)), and
   then the first two lines are the stationarity conditions of
       f(y) = sum_h K_h (b_h . y - theta_h)^2 / 2   subject to   N^T q(y) = 0,
   with multipliers lambda and w0 = scale N lambda / l0: the out-of-plane shape that best
   matches the rest angles among those the bars allow to second order (the mountain and valley
   signs enter through theta). That problem is small and dense; an augmented Lagrangian solves
   it from the least-squares fit of the angles. With u from the lengths, the state's residual
   is O(s^2) where the flat sheet's is O(s), and Newton on the exact model converges from it
   (in the expansion's units: elastori__equilibrated_newton). y, u and w0 scale with s, so the
   problem is posed in the rest angles themselves. */

typedef struct elastori__flat_start {
    int nf, nw, r, nb;        /* free vertices, self-stresses, rank of R, hinges in f and the rigid rows */
    int *perm, *fidx;         /* R^T's column pivots (edges); per vertex its free number or -1 (held) */
    int held;                 /* some vertex is held (anchored): no rigid motions to pin */
    elastori__r nrm[3], e1[3], e2[3];
    elastori__r *RT;          /* 2 nf x E: R^T, then its QR (T11 and, right of it, X = T11^-1 T12) */
    elastori__r *H, *hd, *Ld; /* Hessian (upper triangle, row-major), its diagonal; Cholesky L below it, L's diagonal */
    elastori__r *A;           /* nw x nf: the gradients of N^T q */
    elastori__r *b;           /* 4 per hinge of nb: the angle gradients along n */
    elastori__r *y, *g, *dy, *yt, *pin, *t;
    elastori__r *tau, *lam, *c, *q, *om, *nu, *cr;
    elastori__r *K, *ktau, *kr, *kd, *kwork; /* its Newton: C^T (n x rows), tau, scaled residual and step, QR work */
    elastori__r *kdr, *kdc;                  /* the equilibration of the scaled C: rows, columns */
    elastori__r *knorm;                      /* its QR's column norms */
    int *kperm, *row_of;
} elastori__flat_start;

/* Householder QR with column pivoting of A (rows x cols, column-major, ld = rows), in place:
   A P = Q T, the reflectors below T's diagonal, tau, perm the columns of P. Stops at the first
   |T_kk| <= tol |T_00| and returns that rank. The remaining columns' norms are downdated after
   each reflector and recomputed where that cancels (as LAPACK's dgeqp3). work: rows + cols
   (BLAS builds); norms: 2 cols. */
static int elastori__pivoted_qr(elastori__r *A, int rows, int cols, elastori__r tol, elastori__r *tau, int *perm, elastori__r *work,
                                elastori__r *norms) {
    size_t ld = (size_t)rows;
    int k, j, i, kmax = rows < cols ? rows : cols;
    elastori__r t00 = 0, *vn1 = norms, *vn2 = norms + cols;
    for (j = 0; j < cols; ++j) { perm[j] = j; vn1[j] = vn2[j] = elastori__vnorm(A + (size_t)j * ld, rows); }
    for (k = 0; k < kmax; ++k) {
        int p = k;
        elastori__r beta;
        for (j = k + 1; j < cols; ++j) if (vn1[j] > vn1[p]) p = j;
        if (p != k) {
            elastori__r *a = A + (size_t)k * ld, *o = A + (size_t)p * ld, tmp;
            int ti = perm[p]; perm[p] = perm[k]; perm[k] = ti;
            for (i = 0; i < rows; ++i) { tmp = a[i]; a[i] = o[i]; o[i] = tmp; }
            tmp = vn1[p]; vn1[p] = vn1[k]; vn1[k] = tmp;
            tmp = vn2[p]; vn2[p] = vn2[k]; vn2[k] = tmp;
        }
        beta = elastori__householder(A + (size_t)k * ld + (size_t)k, rows - k, 1, &tau[k]);
        if (k == 0) t00 = ELASTORI_FABS(beta);
        if (!(ELASTORI_FABS(beta) > tol * t00)) return k;
        A[(size_t)k * ld + (size_t)k] = 1;
        elastori__apply_left(A, ld, k, rows - k, tau[k], A + (size_t)k * ld + (size_t)k, k + 1, cols, work);
        A[(size_t)k * ld + (size_t)k] = beta;
        for (j = k + 1; j < cols; ++j) {
            elastori__r t, t2;
            if (vn1[j] == 0) continue;
            t = ELASTORI_FABS(A[(size_t)j * ld + (size_t)k]) / vn1[j];
            t = 1 - t * t;
            if (t < 0) t = 0;
            t2 = t * (vn1[j] / vn2[j]) * (vn1[j] / vn2[j]);
            if (t2 <= ELASTORI_SQRT(ELASTORI__EPS)) vn1[j] = vn2[j] = elastori__vnorm(A + (size_t)j * ld + (size_t)k + 1, rows - k - 1);
            else vn1[j] *= ELASTORI_SQRT(t);
        }
    }
    return kmax;
}

/* x = the least-norm solution of A^T x = b (A: nx x cols, cols >= rank) from its pivoted QR
   (elastori__pivoted_qr): T11^T t = (P^T b) on the rank's rows, t = 0 below, x = Q t. The
   rows of A^T x = b beyond the rank are taken as consistent. */
static void elastori__qr_transpose_solve(const elastori__r *A, int nx, int rank, const elastori__r *tau, const int *perm,
                                         const elastori__r *b, elastori__r *x) {
    size_t ld = (size_t)nx;
    int i, k;
    for (i = 0; i < rank; ++i) {
        elastori__r sum = b[perm[i]];
        for (k = 0; k < i; ++k) sum -= A[(size_t)i * ld + (size_t)k] * x[k];
        x[i] = sum / A[(size_t)i * ld + (size_t)i];
    }
    for (i = rank; i < nx; ++i) x[i] = 0;
    for (k = rank - 1; k >= 0; --k) {
        const elastori__r *v = A + (size_t)k * ld + k;
        elastori__r sum = x[k];
        for (i = k + 1; i < nx; ++i) sum += v[i - k] * x[i];
        sum *= tau[k];
        x[k] -= sum;
        for (i = k + 1; i < nx; ++i) x[i] -= sum * v[i - k];
    }
}

/* The sheet's unit normal (the triangles' area vectors summed) and an in-plane basis. */
static int elastori__sheet_plane(const elastori_model *m, const elastori__r *z, elastori__r *nrm, elastori__r *e1, elastori__r *e2) {
    elastori__r ax[3] = {0, 0, 0}, nn;
    int t, k;
    nrm[0] = nrm[1] = nrm[2] = 0;
    for (t = 0; t < m->nt; ++t) {
        elastori__r u[3], v[3], c[3];
        const elastori__r *a = z + 3 * m->tri[3 * t];
        elastori__sub(u, z + 3 * m->tri[3 * t + 1], a);
        elastori__sub(v, z + 3 * m->tri[3 * t + 2], a);
        elastori__cross(c, u, v);
        for (k = 0; k < 3; ++k) nrm[k] += c[k];
    }
    nn = elastori__vnorm(nrm, 3);
    if (!(nn > 0)) return 0;
    for (k = 0; k < 3; ++k) nrm[k] /= nn;
    k = ELASTORI_FABS(nrm[0]) <= ELASTORI_FABS(nrm[1]) ? 0 : 1;
    if (ELASTORI_FABS(nrm[2]) < ELASTORI_FABS(nrm[k])) k = 2;
    ax[k] = 1; /* the axis least along n */
    elastori__cross(e1, nrm, ax);
    nn = elastori__vnorm(e1, 3);
    for (k = 0; k < 3; ++k) e1[k] /= nn;
    elastori__cross(e2, nrm, e1);
    return 1;
}

/* Lays the scratch out, numbers the free vertices, factors R^T (the self-stresses N =
   P [-X; I], X = T11^-1 T12 overwriting T12) and takes the angle gradients along n. Returns 0
   where the start does not apply: a sheet that is not flat, an anchor without a support or a
   support without an anchor (supports are released while a fold starts). */
static void elastori__flat_start_layout(const elastori_model *m, elastori__flat_start *fs) {
    elastori__r *p = m->fs;
    size_t V = (size_t)m->nv, E = (size_t)m->ne;
    fs->perm = m->fs_int; fs->fidx = m->fs_int + m->ne;
    fs->RT = p; p += 2 * V * E;
    fs->H = p; p += V * V;
    fs->A = p; p += E * V;
    p += 2 * (size_t)m->n; /* the saved states (elastori__flat_start_keep) */
    fs->hd = p; p += V; fs->Ld = p; p += V; fs->y = p; p += V; fs->g = p; p += V; fs->dy = p; p += V; fs->yt = p; p += V;
    fs->pin = p; p += 3 * V; fs->t = p; p += 2 * V;
    fs->tau = p; p += E; fs->lam = p; p += E; fs->c = p; p += E; fs->q = p; p += E; fs->om = p; p += E;
    fs->nu = p; p += E; fs->cr = p; p += E;
    fs->b = p; p += 4 * E;
    fs->K = p; p += (size_t)m->n * (size_t)m->m_max;
    fs->ktau = p; p += (size_t)m->m_max; fs->kr = p; p += (size_t)m->m_max; fs->kd = p; p += (size_t)m->n;
    fs->kwork = p; p += (size_t)m->n + (size_t)m->m_max;
    fs->kdr = p; p += (size_t)m->m_max; fs->kdc = p; p += (size_t)m->n;
    fs->knorm = p; /* 2 m_max */
    fs->kperm = m->fs_int + m->ne + m->nv; fs->row_of = fs->kperm + m->m_max;
}

static int elastori__flat_start_setup(elastori_model *m, elastori__flat_start *fs) {
    size_t E = (size_t)m->ne, ld;
    int u, e, i, j, k, nf = 0;
    for (i = 0; i < m->nh; ++i)
        if (ELASTORI_FABS(m->rho[i]) > (elastori__r)1e-6) return 0;
    elastori__flat_start_layout(m, fs);
    if (!elastori__sheet_plane(m, m->z, fs->nrm, fs->e1, fs->e2)) return 0;
    fs->held = 0;
    for (u = 0; u < m->nv; ++u) {
        if ((m->support[u] != 0) != (m->anchor_of[u] >= 0)) return 0;
        if (m->support[u]) { fs->fidx[u] = -1; fs->held = 1; }
        else fs->fidx[u] = nf++;
    }
    fs->nf = nf;
    fs->nb = m->nactive + m->nrigid;
    /* R^T: column e holds d_e / l0 at v and -d_e / l0 at u, in plane coordinates */
    ld = (size_t)(2 * nf);
    memset(fs->RT, 0, ld * E * sizeof(elastori__r));
    for (e = 0; e < m->ne; ++e) {
        int a = m->edge_v[2 * e], bv = m->edge_v[2 * e + 1];
        elastori__r d[3], d1, d2;
        elastori__sub(d, m->z + 3 * bv, m->z + 3 * a);
        d1 = elastori__dot(d, fs->e1) / m->l0[e]; d2 = elastori__dot(d, fs->e2) / m->l0[e];
        if (fs->fidx[a] >= 0) {
            fs->RT[(size_t)e * ld + 2 * (size_t)fs->fidx[a]] = -d1;
            fs->RT[(size_t)e * ld + 2 * (size_t)fs->fidx[a] + 1] = -d2;
        }
        if (fs->fidx[bv] >= 0) {
            fs->RT[(size_t)e * ld + 2 * (size_t)fs->fidx[bv]] = d1;
            fs->RT[(size_t)e * ld + 2 * (size_t)fs->fidx[bv] + 1] = d2;
        }
    }
    fs->r = elastori__pivoted_qr(fs->RT, 2 * nf, m->ne, (elastori__r)1e3 * ELASTORI__EPS * (elastori__r)(2 * nf + m->ne), fs->tau, fs->perm,
                                 fs->K, fs->kwork); /* (K, kwork: free until the Newton) */
    fs->nw = m->ne - fs->r;
    for (j = fs->r; j < m->ne; ++j) { /* X = T11^-1 T12, column by column */
        elastori__r *x = fs->RT + (size_t)j * ld;
        for (i = fs->r - 1; i >= 0; --i) {
            elastori__r sum = x[i];
            for (k = i + 1; k < fs->r; ++k) sum -= fs->RT[(size_t)k * ld + (size_t)i] * x[k];
            x[i] = sum / fs->RT[(size_t)i * ld + (size_t)i];
        }
    }
    for (i = 0; i < fs->nb; ++i) {
        int h = i < m->nactive ? m->active[i] : m->rigid[i - m->nactive];
        elastori__r gr[12];
        elastori__hinge_derivatives(m->z, m->hinge[h].v, gr, NULL);
        for (j = 0; j < 4; ++j) fs->b[4 * i + j] = elastori__dot(gr + 3 * j, fs->nrm);
    }
    if (!fs->held) { /* the out-of-plane rigid motions (1, p1, p2), orthonormal over the free vertices */
        for (u = 0; u < m->nv; ++u) {
            int f = fs->fidx[u];
            fs->pin[f] = 1;
            fs->pin[nf + f] = elastori__dot(m->z + 3 * u, fs->e1);
            fs->pin[2 * nf + f] = elastori__dot(m->z + 3 * u, fs->e2);
        }
        for (k = 0; k < 3; ++k) {
            elastori__r *pk = fs->pin + (size_t)k * (size_t)nf, nn;
            for (j = 0; j < k; ++j) {
                elastori__r dp = elastori__dotn(pk, fs->pin + (size_t)j * (size_t)nf, nf);
                for (i = 0; i < nf; ++i) pk[i] -= dp * fs->pin[(size_t)j * (size_t)nf + (size_t)i];
            }
            nn = elastori__vnorm(pk, nf);
            for (i = 0; i < nf; ++i) pk[i] = nn > 0 ? pk[i] / nn : 0;
        }
    }
    return nf > 0;
}

/* om = N v over the edges (N = P [-X; I]) */
static void elastori__stress_of(const elastori__flat_start *fs, const elastori__r *v, elastori__r *om) {
    size_t ld = (size_t)(2 * fs->nf);
    int i, k;
    for (i = 0; i < fs->r; ++i) {
        elastori__r sum = 0;
        for (k = 0; k < fs->nw; ++k) sum -= fs->RT[(size_t)(fs->r + k) * ld + (size_t)i] * v[k];
        om[fs->perm[i]] = sum;
    }
    for (k = 0; k < fs->nw; ++k) om[fs->perm[fs->r + k]] = v[k];
}

/* q(y) over the edges, c = N^T q and the rigid rows cr = b . y - rest; returns f(y) */
static elastori__r elastori__flat_start_eval(const elastori_model *m, elastori__flat_start *fs, const elastori__r *y) {
    size_t ld = (size_t)(2 * fs->nf);
    elastori__r f = 0;
    int e, i, k, j;
    for (e = 0; e < m->ne; ++e) {
        int a = fs->fidx[m->edge_v[2 * e]], bv = fs->fidx[m->edge_v[2 * e + 1]];
        elastori__r dlt = (bv >= 0 ? y[bv] : 0) - (a >= 0 ? y[a] : 0);
        fs->q[e] = dlt * dlt / (2 * m->l0[e]);
    }
    for (k = 0; k < fs->nw; ++k) {
        const elastori__r *x = fs->RT + (size_t)(fs->r + k) * ld;
        elastori__r sum = fs->q[fs->perm[fs->r + k]];
        for (i = 0; i < fs->r; ++i) sum -= x[i] * fs->q[fs->perm[i]];
        fs->c[k] = sum;
    }
    for (i = 0; i < fs->nb; ++i) {
        int h = i < m->nactive ? m->active[i] : m->rigid[i - m->nactive];
        elastori__r by = 0, rest = m->edge_rest[m->hinge[h].edge];
        for (j = 0; j < 4; ++j) { int fj = fs->fidx[m->hinge[h].v[j]]; if (fj >= 0) by += fs->b[4 * i + j] * y[fj]; }
        if (i < m->nactive) f += (m->edge_k[m->hinge[h].edge] / m->kref) * m->hinge[h].c * (by - rest) * (by - rest) / 2;
        else fs->cr[i - m->nactive] = by - rest;
    }
    return f;
}

static elastori__r elastori__flat_start_merit(const elastori_model *m, elastori__flat_start *fs, const elastori__r *y, elastori__r mu) {
    elastori__r L = elastori__flat_start_eval(m, fs, y);
    int k;
    for (k = 0; k < fs->nw; ++k) L += fs->lam[k] * fs->c[k] + mu * fs->c[k] * fs->c[k] / 2;
    for (k = 0; k < m->nrigid; ++k) L += fs->nu[k] * fs->cr[k] + mu * fs->cr[k] * fs->cr[k] / 2;
    return L;
}

/* Gradient g and Hessian H (upper triangle and hd) of the augmented Lagrangian at y (after
   elastori__flat_start_eval there). */
static void elastori__flat_start_derivatives(const elastori_model *m, elastori__flat_start *fs, const elastori__r *y, elastori__r mu) {
    size_t nf = (size_t)fs->nf;
    int e, i, j, k, a, bv;
    elastori__r pinw = 0;
    memset(fs->g, 0, nf * sizeof(elastori__r));
    memset(fs->H, 0, nf * nf * sizeof(elastori__r));
    for (i = 0; i < fs->nb; ++i) { /* f, and the rigid rows' penalty */
        int h = i < m->nactive ? m->active[i] : m->rigid[i - m->nactive];
        const int *hv = m->hinge[h].v;
        elastori__r wgt, res;
        if (i < m->nactive) {
            elastori__r by = 0;
            wgt = (m->edge_k[m->hinge[h].edge] / m->kref) * m->hinge[h].c;
            for (j = 0; j < 4; ++j) { int f = fs->fidx[hv[j]]; if (f >= 0) by += fs->b[4 * i + j] * y[f]; }
            res = wgt * (by - m->edge_rest[m->hinge[h].edge]);
        } else {
            wgt = mu;
            res = fs->nu[i - m->nactive] + mu * fs->cr[i - m->nactive];
        }
        for (j = 0; j < 4; ++j) {
            int fj = fs->fidx[hv[j]];
            if (fj < 0) continue;
            fs->g[fj] += res * fs->b[4 * i + j];
            for (k = 0; k < 4; ++k) {
                int fk = fs->fidx[hv[k]];
                if (fk >= fj) fs->H[(size_t)fj * nf + (size_t)fk] += wgt * fs->b[4 * i + j] * fs->b[4 * i + k];
            }
        }
    }
    /* the self-stress terms: om = N (lambda + mu c) weights the stress matrix */
    for (k = 0; k < fs->nw; ++k) fs->t[k] = fs->lam[k] + mu * fs->c[k];
    elastori__stress_of(fs, fs->t, fs->om);
    for (e = 0; e < m->ne; ++e) {
        elastori__r dlt, wl = fs->om[e] / m->l0[e];
        a = fs->fidx[m->edge_v[2 * e]]; bv = fs->fidx[m->edge_v[2 * e + 1]];
        dlt = (bv >= 0 ? y[bv] : 0) - (a >= 0 ? y[a] : 0);
        if (a >= 0) { fs->g[a] -= wl * dlt; fs->H[(size_t)a * nf + (size_t)a] += wl; }
        if (bv >= 0) { fs->g[bv] += wl * dlt; fs->H[(size_t)bv * nf + (size_t)bv] += wl; }
        if (a >= 0 && bv >= 0) fs->H[(size_t)(a < bv ? a : bv) * nf + (size_t)(a < bv ? bv : a)] -= wl;
    }
    /* mu A^T A, A's row k the gradient of c_k: the edge gradients of q combined by N's column k */
    for (k = 0; k < fs->nw; ++k) {
        elastori__r *Ak = fs->A + (size_t)k * nf;
        memset(Ak, 0, nf * sizeof(elastori__r));
        memset(fs->t, 0, (size_t)fs->nw * sizeof(elastori__r));
        fs->t[k] = 1;
        elastori__stress_of(fs, fs->t, fs->om); /* N's column k (the gradient's weights) */
        for (e = 0; e < m->ne; ++e) {
            elastori__r dlt, wl = fs->om[e] / m->l0[e];
            if (wl == 0) continue;
            a = fs->fidx[m->edge_v[2 * e]]; bv = fs->fidx[m->edge_v[2 * e + 1]];
            dlt = (bv >= 0 ? y[bv] : 0) - (a >= 0 ? y[a] : 0);
            if (a >= 0) Ak[a] -= wl * dlt;
            if (bv >= 0) Ak[bv] += wl * dlt;
        }
    }
    for (i = 0; i < fs->nf; ++i)
        for (j = i; j < fs->nf; ++j) {
            elastori__r sum = 0;
            for (k = 0; k < fs->nw; ++k) sum += fs->A[(size_t)k * nf + (size_t)i] * fs->A[(size_t)k * nf + (size_t)j];
            fs->H[(size_t)i * nf + (size_t)j] += mu * sum;
        }
    for (i = 0; i < fs->nf; ++i)
        if (ELASTORI_FABS(fs->H[(size_t)i * nf + (size_t)i]) > pinw) pinw = ELASTORI_FABS(fs->H[(size_t)i * nf + (size_t)i]);
    if (!fs->held) /* the rigid motions change nothing: pinned at the Hessian's scale */
        for (i = 0; i < fs->nf; ++i)
            for (j = i; j < fs->nf; ++j)
                for (k = 0; k < 3; ++k)
                    fs->H[(size_t)i * nf + (size_t)j] += pinw * fs->pin[(size_t)k * nf + (size_t)i] * fs->pin[(size_t)k * nf + (size_t)j];
    for (i = 0; i < fs->nf; ++i) fs->hd[i] = fs->H[(size_t)i * nf + (size_t)i];
}

/* Cholesky of H + delta I (H's upper triangle, diagonal hd) into the strict lower triangle
   and Ld, leaving H's upper triangle as it was. Returns 0 if H + delta I is not positive. */
static int elastori__shifted_cholesky(elastori__flat_start *fs, elastori__r delta) {
    size_t n = (size_t)fs->nf;
    int i, j, k;
    for (j = 0; j < fs->nf; ++j) {
        elastori__r d = fs->hd[j] + delta;
        for (k = 0; k < j; ++k) d -= fs->H[(size_t)j * n + (size_t)k] * fs->H[(size_t)j * n + (size_t)k];
        if (!(d > 0)) return 0;
        fs->Ld[j] = ELASTORI_SQRT(d);
        for (i = j + 1; i < fs->nf; ++i) {
            elastori__r sum = fs->H[(size_t)j * n + (size_t)i];
            for (k = 0; k < j; ++k) sum -= fs->H[(size_t)i * n + (size_t)k] * fs->H[(size_t)j * n + (size_t)k];
            fs->H[(size_t)i * n + (size_t)j] = sum / fs->Ld[j];
        }
    }
    return 1;
}

/* dy = -(L L^T)^-1 g */
static void elastori__cholesky_step(elastori__flat_start *fs) {
    size_t n = (size_t)fs->nf;
    int i, k;
    for (i = 0; i < fs->nf; ++i) {
        elastori__r sum = -fs->g[i];
        for (k = 0; k < i; ++k) sum -= fs->H[(size_t)i * n + (size_t)k] * fs->dy[k];
        fs->dy[i] = sum / fs->Ld[i];
    }
    for (i = fs->nf - 1; i >= 0; --i) {
        elastori__r sum = fs->dy[i];
        for (k = i + 1; k < fs->nf; ++k) sum -= fs->H[(size_t)k * n + (size_t)i] * fs->dy[k];
        fs->dy[i] = sum / fs->Ld[i];
    }
}

#define ELASTORI__FLAT_START_OUTER 40 /* multiplier updates of the augmented Lagrangian */
#define ELASTORI__FLAT_START_INNER 40 /* Newton steps on it per update */
#define ELASTORI__FLAT_START_KKT 15 /* Newton steps on the sparse start's KKT conditions (4x once they contract) */
/* the sparse start's KKT solve: the penalty of its factored S relative to the Hessian's diagonal */
#ifdef ELASTORI_FLOAT
#define ELASTORI__START_REG 1e3f
#else
#define ELASTORI__START_REG 1e8
#endif

/* Minimizes the augmented Lagrangian for the current multipliers and mu from fs->y. */
static void elastori__flat_start_inner(const elastori_model *m, elastori__flat_start *fs, elastori__r mu) {
    int it, i;
    for (it = 0; it < ELASTORI__FLAT_START_INNER; ++it) {
        elastori__r delta = 0, L0, slope = 0, step = 1, big = 0, ybig = 0, maxd = 0;
        elastori__flat_start_eval(m, fs, fs->y);
        elastori__flat_start_derivatives(m, fs, fs->y, mu);
        for (i = 0; i < fs->nf; ++i) if (ELASTORI_FABS(fs->hd[i]) > maxd) maxd = ELASTORI_FABS(fs->hd[i]);
        while (!elastori__shifted_cholesky(fs, delta)) {
            delta = delta > 0 ? 4 * delta : (elastori__r)1e3 * ELASTORI__EPS * (maxd > 0 ? maxd : 1);
            if (!(delta < (elastori__r)1e30)) return;
        }
        elastori__cholesky_step(fs);
        for (i = 0; i < fs->nf; ++i) slope += fs->g[i] * fs->dy[i];
        L0 = elastori__flat_start_merit(m, fs, fs->y, mu);
        for (;;) { /* Armijo */
            for (i = 0; i < fs->nf; ++i) fs->yt[i] = fs->y[i] + step * fs->dy[i];
            if (elastori__flat_start_merit(m, fs, fs->yt, mu) <= L0 + (elastori__r)1e-4 * step * slope) break;
            step /= 2;
            if (step < (elastori__r)1e-12) return;
        }
        for (i = 0; i < fs->nf; ++i) {
            fs->y[i] = fs->yt[i];
            if (ELASTORI_FABS(step * fs->dy[i]) > big) big = ELASTORI_FABS(step * fs->dy[i]);
            if (ELASTORI_FABS(fs->y[i]) > ybig) ybig = ELASTORI_FABS(fs->y[i]);
        }
        if (big <= (elastori__r)1e2 * ELASTORI__EPS * (1 + ybig)) return;
    }
}

/* The second-order shape y and its multipliers (see above); returns 0 if it did not converge. */
static int elastori__flat_start_shape(const elastori_model *m, elastori__flat_start *fs) {
    elastori__r mu = 0, viol = 0, ybig = 0;
    int outer, k, i;
    memset(fs->y, 0, (size_t)fs->nf * sizeof(elastori__r));
    memset(fs->lam, 0, (size_t)fs->nw * sizeof(elastori__r));
    memset(fs->nu, 0, (size_t)(m->nrigid > 0 ? m->nrigid : 1) * sizeof(elastori__r));
    for (outer = 0; outer <= ELASTORI__FLAT_START_OUTER; ++outer) {
        elastori__flat_start_inner(m, fs, mu);
        elastori__flat_start_eval(m, fs, fs->y);
        viol = 0; ybig = 0;
        for (k = 0; k < fs->nw; ++k) if (ELASTORI_FABS(fs->c[k]) > viol) viol = ELASTORI_FABS(fs->c[k]);
        for (k = 0; k < m->nrigid; ++k) if (ELASTORI_FABS(fs->cr[k]) > viol) viol = ELASTORI_FABS(fs->cr[k]);
        for (i = 0; i < fs->nf; ++i) if (ELASTORI_FABS(fs->y[i]) > ybig) ybig = ELASTORI_FABS(fs->y[i]);
        if (!elastori__finite(viol) || !elastori__finite(ybig)) return 0;
        ELASTORI__TRACE(("  second-order start: mu %.3g, |N^T q| %.3e, |y| %.3e\n", (double)mu, (double)viol, (double)ybig));
        if (viol <= (elastori__r)1e2 * ELASTORI__EPS * (1 + ybig * ybig)) {
            for (k = 0; k < fs->nw; ++k) fs->lam[k] += mu * fs->c[k]; /* the multipliers' last estimate */
            for (k = 0; k < m->nrigid; ++k) fs->nu[k] += mu * fs->cr[k];
            return 1;
        }
        if (mu == 0) mu = 1 / viol; /* from the angles' least-squares fit */
        else {
            for (k = 0; k < fs->nw; ++k) fs->lam[k] += mu * fs->c[k];
            for (k = 0; k < m->nrigid; ++k) fs->nu[k] += mu * fs->cr[k];
            mu *= 4;
        }
    }
    return 0;
}

/* Writes the start into m->z: x + y n + u (u the least-norm solution of R u = -q from R^T's QR),
   the force densities scale N lambda / l0 and the rigid moments -scale nu. */
static void elastori__flat_start_state(elastori_model *m, elastori__flat_start *fs) {
    int e, i, k, u;
    elastori__flat_start_eval(m, fs, fs->y);
    for (e = 0; e < m->ne; ++e) fs->q[e] = -fs->q[e];
    elastori__qr_transpose_solve(fs->RT, 2 * fs->nf, fs->r, fs->tau, fs->perm, fs->q, fs->t); /* R u = -q */
    for (u = 0; u < m->nv; ++u) {
        int f = fs->fidx[u];
        if (f < 0) continue;
        for (k = 0; k < 3; ++k) m->z[3 * u + k] += fs->y[f] * fs->nrm[k] + fs->t[2 * f] * fs->e1[k] + fs->t[2 * f + 1] * fs->e2[k];
    }
    elastori__stress_of(fs, fs->lam, fs->om);
    for (e = 0; e < m->ne; ++e) m->z[3 * m->nv + e] = m->scale * fs->om[e] / m->l0[e];
    for (i = 0; i < m->nrigid; ++i) m->z[3 * m->nv + m->ne + i] = -m->scale * fs->nu[i];
    elastori__accept_angles(m);
    elastori__drop_kept_factor(m);
}

/* Rows of X (row j at X + j stride, cols entries) from the model's frame to the start's: each
   vertex's equilibrium rows to (e1, e2, n / sc), lengths over sc^2, anchors to (e1 / sc^2,
   e2 / sc^2, n / sc), rigid rows over sc. */
static void elastori__flat_start_scale_rows(const elastori_model *m, const elastori__flat_start *fs, elastori__r sc, elastori__r *X,
                                            size_t stride, int cols) {
    int u, i, k, row, e;
    for (u = 0; u < m->nv + m->nanchors; ++u) {
        int r0 = u < m->nv ? fs->row_of[u] : 3 * (m->nv - m->nsupports) + m->ne + 3 * (u - m->nv);
        elastori__r in = u < m->nv ? 1 : 1 / (sc * sc);
        if (r0 < 0) continue;
        for (i = 0; i < cols; ++i) {
            elastori__r v[3];
            for (k = 0; k < 3; ++k) v[k] = X[(size_t)(r0 + k) * stride + (size_t)i];
            X[(size_t)r0 * stride + (size_t)i] = elastori__dot(v, fs->e1) * in;
            X[(size_t)(r0 + 1) * stride + (size_t)i] = elastori__dot(v, fs->e2) * in;
            X[(size_t)(r0 + 2) * stride + (size_t)i] = elastori__dot(v, fs->nrm) / sc;
        }
    }
    row = 3 * (m->nv - m->nsupports);
    for (e = 0; e < m->ne; ++e)
        for (i = 0; i < cols; ++i) X[(size_t)(row + e) * stride + (size_t)i] /= sc * sc;
    row += m->ne + 3 * m->nanchors;
    for (k = 0; k < m->nrigid; ++k)
        for (i = 0; i < cols; ++i) X[(size_t)(row + k) * stride + (size_t)i] /= sc;
}

/* Ruiz's equilibration of the rows x cols matrix whose row j is at K + j cols: row and
   column scalings dr, dc (K becomes diag(dr) K diag(dc)) that bring every row's and column's
   largest entry near 1. A rank decision on K then compares directions, not units: the stiff
   slivers of a mesh make C's entries span many orders of magnitude. */
#define ELASTORI__EQUILIBRATION_SWEEPS 10
/* v[0], v[stride], ... (len entries) times 1 / sqrt(their largest magnitude) (one Ruiz step), the factor into *d */
static void elastori__ruiz_scale(elastori__r *v, int len, size_t stride, elastori__r *d) {
    elastori__r big = 0, f;
    int i;
    for (i = 0; i < len; ++i) if (ELASTORI_FABS(v[(size_t)i * stride]) > big) big = ELASTORI_FABS(v[(size_t)i * stride]);
    if (!(big > 0)) return;
    f = 1 / ELASTORI_SQRT(big);
    *d *= f;
    for (i = 0; i < len; ++i) v[(size_t)i * stride] *= f;
}

static void elastori__equilibrate(elastori__r *K, int cols, int rows, elastori__r *dr, elastori__r *dc) {
    int sweep, i, j;
    for (j = 0; j < rows; ++j) dr[j] = 1;
    for (i = 0; i < cols; ++i) dc[i] = 1;
    for (sweep = 0; sweep < ELASTORI__EQUILIBRATION_SWEEPS; ++sweep) {
        for (j = 0; j < rows; ++j) elastori__ruiz_scale(K + (size_t)j * (size_t)cols, cols, 1, &dr[j]);
        for (i = 0; i < cols; ++i) elastori__ruiz_scale(K + i, rows, (size_t)cols, &dc[i]);
    }
}

/* |r| of the exact model at z, in the start's row scaling (into fs->kr) */
static elastori__r elastori__flat_start_residual(elastori_model *m, elastori__flat_start *fs, const elastori__r *z, elastori__r sc) {
    int rows = elastori__rows(m);
    int i;
    elastori__residual_at(m, z, fs->kr, m->d0);
    elastori__flat_start_scale_rows(m, fs, sc, fs->kr, 1, 1);
    for (i = 0; i < rows; ++i) fs->kr[i] *= fs->kdr[i];
    return elastori__vnorm(fs->kr, rows);
}

/* The equilibrated Newton's step on the sparse back-end: Ruiz's scaling computed on C's entries
   where the KKT matrix holds them (each of its off-diagonal entries is one of C's), the scaled
   matrix factored in the kept factor's pattern and the minimum-norm step of diag(dr) C diag(dc)
   w = -diag(dr) r found by refinement, whose products are scaled the same way (sp.scale, the
   scales dc then dr). A factor of the KKT's size in place of the dense pivoted QR of C. */
static void elastori__sparse_equilibrate(elastori_model *m, elastori__r *d, elastori__r *big) {
    int n = m->n, N = m->sp.N, sweep, side, k, p, i;
    m->sp.scale = NULL; /* C's own entries (d may be the last step's scales) */
    elastori__sparse_values(m, 1);
    for (i = 0; i < N; ++i) d[i] = 1;
    for (sweep = 0; sweep < ELASTORI__EQUILIBRATION_SWEEPS; ++sweep)
        for (side = 0; side < 2; ++side) { /* the rows' largest entries, then the columns' */
            memset(big, 0, (size_t)N * sizeof(elastori__r));
            for (k = 0; k < N; ++k)
                for (p = m->sp.Kp[k] + 1; p < m->sp.Kp[k + 1]; ++p) {
                    int a = m->sp.perm[k], b = m->sp.perm[m->sp.Ki[p]], at = (a >= n) == (side == 0) ? a : b;
                    elastori__r v = ELASTORI_FABS(m->sp.Kx[p]) * d[a] * d[b];
                    if (v > big[at]) big[at] = v;
                }
            for (i = side ? 0 : n; i < (side ? n : N); ++i) if (big[i] > 0) d[i] /= ELASTORI_SQRT(big[i]);
        }
}

/* |diag(dr) r| at z (r in the full row numbering, into out; scratch r_trial) */
static elastori__r elastori__sparse_scaled_residual(elastori_model *m, const elastori__r *z, elastori__r *out) {
    int i, mr = elastori__full_rows(m);
    elastori__residual_at(m, z, m->r_trial, m->d0);
    elastori__rows_to_full(m, m->r_trial, out);
    for (i = 0; i < mr; ++i) out[i] *= m->sp.scale[m->n + i];
    return elastori__vnorm(out, mr);
}

/* The step into m->dz; returns the scaled |r| at the state, or -1 when a factorization fails.
   A refinement that stalls with a fresh factor lowers eps, as elastori__kkt_lower_eps does. */
static elastori__r elastori__sparse_equilibrated_step(elastori_model *m, const elastori_settings *st, elastori_info *info) {
    int n = m->n, N = m->sp.N, i;
    elastori__r *d = m->sp.full, *b = m->sp.rhs, rn, eps = elastori__kkt_eps(m), tol = elastori__newton_forcing(info, st);
    elastori__jacobian_blocks(m, m->z);
    elastori__sparse_equilibrate(m, d, m->sp.b);
    m->sp.scale = d;
    rn = elastori__sparse_scaled_residual(m, m->z, b + n);
    for (i = 0; i < n; ++i) b[i] = 0;
    for (i = n; i < N; ++i) b[i] = -b[i];
    for (;;) {
        elastori__sparse_values(m, eps); /* scaled: sp.scale is set */
        m->factor_count++;
        m->sp.valid = 0; /* not the model's factor */
        if (!elastori__ldl_factor(m)) return -1;
        info->refinements += elastori__kkt_solve(m, b, m->sp.s, tol);
        if (!elastori__kkt_stalled(m, tol) || !(eps > ELASTORI__KKT_EPS_MIN)) break;
        eps *= (elastori__r)1e-2;
    }
    for (i = 0; i < n; ++i) m->dz[i] = d[i] * m->sp.s[i];
    return rn;
}

/* The dense step (fs: the start's scratch) into m->dz; returns the scaled |r| at the state. */
static elastori__r elastori__dense_equilibrated_step(elastori_model *m, elastori__flat_start *fs, elastori__r sc,
                                                    const elastori_settings *st, elastori_info *info) {
    int rows = elastori__rows(m), n = m->n, u, i, j, k;
    elastori__r rn;
    elastori__jacobian_blocks(m, m->z);
    elastori__dense_from_blocks(m, fs->K, fs->row_of);
    for (j = 0; j < rows; ++j) /* columns: positions to the start's frame and units */
        for (u = 0; u < m->nv; ++u) {
            elastori__r *c = fs->K + (size_t)j * (size_t)n + 3 * (size_t)u, v[3];
            v[0] = c[0]; v[1] = c[1]; v[2] = c[2];
            c[0] = elastori__dot(v, fs->e1) * sc * sc; c[1] = elastori__dot(v, fs->e2) * sc * sc; c[2] = elastori__dot(v, fs->nrm) * sc;
        }
    elastori__flat_start_scale_rows(m, fs, sc, fs->K, (size_t)n, n);
    elastori__equilibrate(fs->K, n, rows, fs->kdr, fs->kdc);
    rn = elastori__flat_start_residual(m, fs, m->z, sc);
    info->rank = elastori__pivoted_qr(fs->K, n, rows, st->rank_tolerance, fs->ktau, fs->kperm, fs->kwork, fs->knorm);
    info->nullity = n - info->rank;
    m->factor_count++;
    for (i = 0; i < rows; ++i) fs->kr[i] = -fs->kr[i];
    elastori__qr_transpose_solve(fs->K, n, info->rank, fs->ktau, fs->kperm, fs->kr, fs->kd);
    for (i = 0; i < n; ++i) fs->kd[i] *= fs->kdc[i];
    for (u = 0; u < m->nv; ++u) { /* back to the model's frame and units */
        elastori__r a = fs->kd[3 * u] * sc * sc, b = fs->kd[3 * u + 1] * sc * sc, c = fs->kd[3 * u + 2] * sc;
        for (k = 0; k < 3; ++k) m->dz[3 * u + k] = a * fs->e1[k] + b * fs->e2[k] + c * fs->nrm[k];
    }
    for (i = 3 * m->nv; i < n; ++i) m->dz[i] = fs->kd[i];
    return rn;
}

/* Newton on the exact model with a dense, equilibrated C (in the start's scratch). From the
   second-order start, in its scaling: positions in the frame (e1, e2, n), in-plane in units of
   sc^2 and normal in units of sc (sc the largest rest angle), equilibrium rows' normal part
   over sc, lengths over sc^2: the orders of the expansion, so that the scaled C tends to the
   expansion's regular Jacobian as sc -> 0, where C itself has singular values of order sc^2.
   Then Ruiz's equilibration, so that the rank decision compares directions, not the units of
   stiff slivers. (sc = 1 with the coordinate axes as the frame: only the equilibration.)
   Converged as elastori__converged says. fs NULL: the sparse back-end's step (sc 1). */
static elastori_status elastori__equilibrated_newton(elastori_model *m, elastori__flat_start *fs, elastori__r sc,
                                                     const elastori_settings *st, elastori_info *info) {
    int rows = elastori__rows(m), n = m->n, it, u, i, r = 0, slow = 0;
    if (fs) for (u = 0; u < m->nv; ++u) { fs->row_of[u] = m->support[u] ? -1 : r; if (!m->support[u]) r += 3; }
    for (it = 0;; ++it) {
        elastori__r t = 1, trial = 0, rn;
        int tries;
        elastori__residual_at(m, m->z, m->r, m->d0);
        if (!elastori__all_finite(m->r, rows)) return ELASTORI_STATUS_NON_FINITE;
        elastori__measure(m, m->r, info);
        if (elastori__converged(m, info, st->tolerance)) return ELASTORI_STATUS_CONVERGED;
        /* three slow steps far from the solution: not Newton's regime (near it, slow steps are a
           nearly singular C, and they still gain) */
        if (it >= st->max_newton || (slow >= 3 && !(info->equilibrium_residual <= ELASTORI_SQRT(st->tolerance) &&
                                                    info->length_residual <= ELASTORI_SQRT(st->tolerance))))
            return it >= st->max_newton ? ELASTORI_STATUS_MAX_NEWTON : ELASTORI_STATUS_STALLED;
        rn = fs ? elastori__dense_equilibrated_step(m, fs, sc, st, info) : elastori__sparse_equilibrated_step(m, st, info);
        info->newton_iterations++;
        if (!(rn >= 0)) return ELASTORI_STATUS_STALLED;
        if (!elastori__all_finite(m->dz, n)) return ELASTORI_STATUS_NON_FINITE;
        for (tries = 0; tries < 12; ++tries, t /= 2) {
            for (i = 0; i < n; ++i) m->z_trial[i] = m->z[i] + t * m->dz[i];
            trial = fs ? elastori__flat_start_residual(m, fs, m->z_trial, sc) : elastori__sparse_scaled_residual(m, m->z_trial, m->sp.b);
            if (trial < rn) break;
        }
        ELASTORI__TRACE(("    equilibrated newton %d: |r| %.3e -> %.3e, t %.3g, rank %d\n", it, (double)rn, (double)trial, (double)t,
                         fs ? info->rank : -1));
        if (!(trial < rn)) return ELASTORI_STATUS_STALLED;
        slow = trial > (elastori__r)0.5 * rn ? slow + 1 : 0;
        memcpy(m->z, m->z_trial, (size_t)n * sizeof(elastori__r));
        elastori__accept_angles(m);
    }
}

/* The two states a fold off the flat sheet keeps: 0 the flat one, 1 the start's equilibrium. */
static elastori__r *elastori__flat_start_keep(const elastori_model *m, int which) {
    size_t V = (size_t)m->nv, E = (size_t)m->ne;
    return m->fs + 2 * V * E + V * V + E * V + (size_t)which * (size_t)m->n;
}

/* From the flat state: the second-order start, then Newton on the exact model. On failure the
   flat state is put back. */
static elastori_status elastori__second_order_start(elastori_model *m, const elastori_settings *s, elastori_info *info) {
    elastori__flat_start fs;
    elastori_status st = ELASTORI_STATUS_STALLED;
    int ok;
    memcpy(elastori__flat_start_keep(m, 0), m->z, (size_t)m->n * sizeof(elastori__r));
    elastori__release_supports(m, 1);
    ok = elastori__flat_start_setup(m, &fs) && elastori__flat_start_shape(m, &fs);
    if (ok) elastori__flat_start_state(m, &fs);
    elastori__release_supports(m, 0);
    if (ok) {
        elastori__r sc = 0;
        int i;
        for (i = 0; i < m->nactive + m->nrigid; ++i) {
            int h = i < m->nactive ? m->active[i] : m->rigid[i - m->nactive];
            if (ELASTORI_FABS(m->edge_rest[m->hinge[h].edge]) > sc) sc = ELASTORI_FABS(m->edge_rest[m->hinge[h].edge]);
        }
        st = sc > 0 ? elastori__equilibrated_newton(m, &fs, sc, s, info) : ELASTORI_STATUS_STALLED;
        elastori__drop_kept_factor(m);
    }
    ELASTORI__TRACE(("second-order start: %s, %s (equilibrium %.3e, lengths %.3e)\n", ok ? "shape found" : "no shape",
                     elastori_status_string(st), (double)info->equilibrium_residual, (double)info->length_residual));
    if (st != ELASTORI_STATUS_CONVERGED) {
        memcpy(m->z, elastori__flat_start_keep(m, 0), (size_t)m->n * sizeof(elastori__r));
        elastori__accept_angles(m);
        elastori__drop_kept_factor(m);
    }
    return st;
}

/* The equilibrated Newton (elastori__equilibrated_newton) in the coordinate axes from the current
   state; when it neither converges nor overflows, that state is put back. The sparse back-end's
   own step in double; in float the dense one (with the sparse step, whose refinement works
   against eps = 1e-5, a flat Miura 10x10 drag built with -march=native converged in 3 of 6
   frames, with the dense QR in 6). */
#ifdef ELASTORI_FLOAT
#define ELASTORI__SPARSE_EQUILIBRATED 0
#else
#define ELASTORI__SPARSE_EQUILIBRATED 1
#endif
static elastori_status elastori__try_equilibrated(elastori_model *m, const elastori_settings *s, elastori_info *info) {
    elastori__flat_start fs;
    elastori_status st;
    int k, sparse = ELASTORI__SPARSE_EQUILIBRATED && m->solver == ELASTORI_SOLVER_SPARSE;
    elastori__r *keep = sparse ? m->sp.save : elastori__flat_start_keep(m, 1); /* (z_backup is the frame's undo) */
    elastori__flat_start_layout(m, &fs);
    for (k = 0; k < 3; ++k) fs.e1[k] = fs.e2[k] = fs.nrm[k] = 0;
    fs.e1[0] = fs.e2[1] = fs.nrm[2] = 1;
    memcpy(keep, m->z, (size_t)m->n * sizeof(elastori__r));
    st = elastori__equilibrated_newton(m, sparse ? NULL : &fs, 1, s, info);
    m->sp.scale = NULL;
    ELASTORI__TRACE(("  equilibrated: %s\n", elastori_status_string(st)));
    if (st != ELASTORI_STATUS_CONVERGED && st != ELASTORI_STATUS_NON_FINITE) {
        memcpy(m->z, keep, (size_t)m->n * sizeof(elastori__r));
        elastori__accept_angles(m);
    }
    elastori__drop_kept_factor(m);
    return st;
}

/* The second-order start in sparse form (sheets without the dense start's scratch, on the
   sparse back-end): the same problem with the in-plane second-order displacements u as
   unknowns beside y, the E length rows R u + q(y) = 0 as the constraints (their multipliers
   are then a self-stress: stationarity in u is R^T lambda = 0), so that no null-space basis N
   is needed and the augmented Lagrangian's Hessian in (u1, u2, y) per vertex has the vertex
   graph's 3 x 3 block pattern, factored by the energy's Cholesky (elastori__vchol_factor).
   Unknowns X: 3 per vertex (u along e1, e2; y along the normal), 0 on the pinned vertices. */
typedef struct elastori__sparse_start {
    elastori__r nrm[3], e1[3], e2[3];
    int nx, nc;                 /* 3 V unknowns; E + R constraints */
    elastori__r *X, *T, *G, *P; /* n each: (X, lambda, nu) now and on trial; gradient; step */
    elastori__r *P2;            /* n: the KKT step's second-order correction */
    elastori__r *lam, *nu;      /* X + 3 V: the length rows' multipliers, then the rigid rows' */
    elastori__r *c, *cr;        /* E + R: the constraint values, the rigid rows' at c + E */
    elastori__r *s, *d;         /* n each: the KKT solve's residual and correction */
    elastori__r *wx;            /* n: a product's result */
    elastori__r *keep;          /* n: (X, lambda, nu) before a KKT Newton that may fail */
    elastori__r *b;             /* 4 per active and rigid hinge: its angle's gradient along the normal */
} elastori__sparse_start;

/* The augmented Lagrangian f + lambda^T c + mu |c|^2 / 2 at Z = (X, lambda, nu) (c filled). */
static elastori__r elastori__sparse_start_merit(const elastori_model *m, elastori__sparse_start *ss, const elastori__r *Z, elastori__r mu) {
    const elastori__r *lam = Z + ss->nx, *nu = lam + m->ne;
    elastori__r L = 0;
    int e, i, j;
    for (e = 0; e < m->ne; ++e) {
        int a = m->edge_v[2 * e], bv = m->edge_v[2 * e + 1];
        elastori__r d[3], d1, d2, dy, c;
        elastori__sub(d, m->z + 3 * bv, m->z + 3 * a);
        d1 = elastori__dot(d, ss->e1) / m->l0[e]; d2 = elastori__dot(d, ss->e2) / m->l0[e];
        dy = Z[3 * bv + 2] - Z[3 * a + 2];
        c = d1 * (Z[3 * bv] - Z[3 * a]) + d2 * (Z[3 * bv + 1] - Z[3 * a + 1]) + dy * dy / (2 * m->l0[e]);
        ss->c[e] = c;
        L += lam[e] * c + mu * c * c / 2;
    }
    for (i = 0; i < m->nactive + m->nrigid; ++i) {
        int h = i < m->nactive ? m->active[i] : m->rigid[i - m->nactive];
        elastori__r by = -m->edge_rest[m->hinge[h].edge];
        for (j = 0; j < 4; ++j) by += ss->b[4 * i + j] * Z[3 * m->hinge[h].v[j] + 2];
        if (i < m->nactive) L += (m->edge_k[m->hinge[h].edge] / m->kref) * m->hinge[h].c * by * by / 2;
        else { ss->cr[i - m->nactive] = by; L += nu[i - m->nactive] * by + mu * by * by / 2; }
    }
    return L;
}

/* A length row's gradient at X: g over (u1, u2, y) of its two vertices vx. */
static void elastori__sparse_start_row(const elastori_model *m, const elastori__sparse_start *ss, const elastori__r *X, int e,
                                       elastori__r *g, int *vx, int *cp) {
    int a = m->edge_v[2 * e], bv = m->edge_v[2 * e + 1], k;
    elastori__r d[3];
    elastori__sub(d, m->z + 3 * bv, m->z + 3 * a);
    g[3] = elastori__dot(d, ss->e1) / m->l0[e]; g[4] = elastori__dot(d, ss->e2) / m->l0[e];
    g[5] = (X[3 * bv + 2] - X[3 * a + 2]) / m->l0[e];
    g[0] = -g[3]; g[1] = -g[4]; g[2] = -g[5];
    for (k = 0; k < 6; ++k) { vx[k] = k < 3 ? a : bv; cp[k] = k % 3; }
}

/* Adds w g_p g_q^T to S over the entries (vertex vx[p], component cp[p]) of a term's gradient g. */
static void elastori__sparse_start_outer(elastori_model *m, int cnt, const int *vx, const int *cp, const elastori__r *g, elastori__r w) {
    int p, q;
    for (p = 0; p < cnt; ++p) {
        if (m->support[vx[p]] || g[p] == 0) continue;
        for (q = 0; q < cnt; ++q) {
            if (m->support[vx[q]]) continue;
            m->vc.S[9 * elastori__block_index(m, vx[p], vx[q]) + 3 * cp[p] + cp[q]] += w * g[p] * g[q];
        }
    }
}

/* At ss->X (after elastori__sparse_start_merit there): the gradient ss->G of f + sigma^T c and,
   into the energy Cholesky's S, the Hessian of that plus mu_h J^T J, where sigma = multipliers
   + mu_s c. The augmented Lagrangian's derivatives are mu_h = mu_s = mu; the KKT step's are
   mu_s = 0 (the Lagrangian's) with a large mu_h. Pinned vertices get identity rows. */
static void elastori__sparse_start_derivatives(elastori_model *m, elastori__sparse_start *ss, elastori__r mu_h, elastori__r mu_s) {
    int e, i, j, u, k, p;
    const elastori__r *X = ss->X;
    memset(ss->G, 0, (size_t)ss->nx * sizeof(elastori__r));
    memset(m->vc.S, 0, (size_t)9 * (size_t)m->nnb * sizeof(elastori__r));
    for (e = 0; e < m->ne; ++e) {
        int vx[6], cp[6];
        elastori__r g[6], sig = ss->lam[e] + mu_s * ss->c[e];
        elastori__sparse_start_row(m, ss, X, e, g, vx, cp);
        for (k = 0; k < 6; ++k) if (!m->support[vx[k]]) ss->G[3 * vx[k] + cp[k]] += sig * g[k];
        elastori__sparse_start_outer(m, 6, vx, cp, g, mu_h);
        { /* sig times the Hessian of q: (1/l0) [1 -1; -1 1] on (y_a, y_b) */
            elastori__r gy[2]; int vy[2], cy[2];
            gy[0] = -1; gy[1] = 1; vy[0] = vx[0]; vy[1] = vx[3]; cy[0] = cy[1] = 2;
            elastori__sparse_start_outer(m, 2, vy, cy, gy, sig / m->l0[e]);
        }
    }
    for (i = 0; i < m->nactive + m->nrigid; ++i) {
        int h = i < m->nactive ? m->active[i] : m->rigid[i - m->nactive], cp[4];
        const int *hv = m->hinge[h].v;
        elastori__r by = -m->edge_rest[m->hinge[h].edge], wgt, res;
        for (j = 0; j < 4; ++j) { by += ss->b[4 * i + j] * X[3 * hv[j] + 2]; cp[j] = 2; }
        if (i < m->nactive) { wgt = (m->edge_k[m->hinge[h].edge] / m->kref) * m->hinge[h].c; res = wgt * by; }
        else { wgt = mu_h; res = ss->nu[i - m->nactive] + mu_s * by; }
        for (j = 0; j < 4; ++j) if (!m->support[hv[j]]) ss->G[3 * hv[j] + 2] += res * ss->b[4 * i + j];
        elastori__sparse_start_outer(m, 4, hv, cp, ss->b + 4 * i, wgt);
    }
    for (u = 0; u < m->nv; ++u) {
        if (!m->support[u]) continue;
        for (p = m->nb_start[u]; p < m->nb_start[u + 1]; ++p) memset(m->vc.S + 9 * p, 0, 9 * sizeof(elastori__r));
        for (k = 0; k < 3; ++k) m->vc.S[9 * m->nb_start[u] + 4 * k] = 1;
    }
}

/* The largest diagonal entry of S over the free vertices' components. */
static elastori__r elastori__sparse_start_maxdiag(const elastori_model *m) {
    elastori__r maxd = 0;
    int i, k;
    for (i = 0; i < m->nv; ++i)
        if (!m->support[i])
            for (k = 0; k < 3; ++k)
                if (ELASTORI_FABS(m->vc.S[9 * m->nb_start[i] + 4 * k]) > maxd) maxd = ELASTORI_FABS(m->vc.S[9 * m->nb_start[i] + 4 * k]);
    return maxd > 0 ? maxd : 1;
}

/* Factors S + delta I (free vertices), growing delta from a quarter of *last until the factor
   exists (the inertia correction: S is then positive definite); the delta used in *last. 0 if
   no shift up to 1e30 |S| makes it factor. */
static int elastori__sparse_start_factor(elastori_model *m, elastori__r *last) {
    elastori__r maxd = elastori__sparse_start_maxdiag(m), delta = *last / 4, applied = 0;
    int i, k;
    for (;;) {
        if (delta > applied) {
            for (i = 0; i < m->nv; ++i) if (!m->support[i]) for (k = 0; k < 3; ++k) m->vc.S[9 * m->nb_start[i] + 4 * k] += delta - applied;
            applied = delta;
        }
        if (elastori__vchol_factor(m)) { *last = delta; return 1; }
        delta = delta > 0 ? 4 * delta : (elastori__r)1e3 * ELASTORI__EPS * maxd;
        if (!(delta < (elastori__r)1e30 * maxd)) return 0;
    }
}

/* x = S^-1 rhs with the factor of elastori__sparse_start_factor (pinned components 0). */
static void elastori__sparse_start_solve(elastori_model *m, const elastori__r *rhs, elastori__r *x) {
    int V = m->nv, k, i;
    for (k = 0; k < V; ++k) for (i = 0; i < 3; ++i) m->vc.b[3 * k + i] = rhs[3 * m->vc.order[k] + i];
    elastori__vchol_solve(m, m->vc.b);
    for (k = 0; k < V; ++k) for (i = 0; i < 3; ++i) x[3 * m->vc.order[k] + i] = m->support[m->vc.order[k]] ? 0 : m->vc.b[3 * k + i];
}

/* out = [W + delta I, J^T; J, 0] v at ss->X, v = (x, multipliers) (n each): W the Lagrangian's
   Hessian (f's and lambda times q's; the rigid rows are linear), J the constraints' Jacobian.
   Pinned vertices' components are 0 in and out. */
static void elastori__sparse_start_kkt_apply(const elastori_model *m, const elastori__sparse_start *ss, elastori__r delta,
                                             const elastori__r *v, elastori__r *out) {
    int nx = ss->nx, e, i, j, k, u;
    memset(out, 0, (size_t)(nx + ss->nc) * sizeof(elastori__r));
    for (e = 0; e < m->ne; ++e) {
        int vx[6], cp[6];
        elastori__r g[6], jv = 0, t;
        elastori__sparse_start_row(m, ss, ss->X, e, g, vx, cp);
        for (k = 0; k < 6; ++k) if (!m->support[vx[k]]) { jv += g[k] * v[3 * vx[k] + cp[k]]; out[3 * vx[k] + cp[k]] += g[k] * v[nx + e]; }
        out[nx + e] = jv;
        t = ss->lam[e] / m->l0[e] * (v[3 * vx[3] + 2] - v[3 * vx[0] + 2]);
        if (!m->support[vx[3]]) out[3 * vx[3] + 2] += t;
        if (!m->support[vx[0]]) out[3 * vx[0] + 2] -= t;
    }
    for (i = 0; i < m->nactive + m->nrigid; ++i) {
        int h = i < m->nactive ? m->active[i] : m->rigid[i - m->nactive];
        const int *hv = m->hinge[h].v;
        elastori__r bv = 0, w;
        for (j = 0; j < 4; ++j) if (!m->support[hv[j]]) bv += ss->b[4 * i + j] * v[3 * hv[j] + 2];
        if (i < m->nactive) w = (m->edge_k[m->hinge[h].edge] / m->kref) * m->hinge[h].c * bv;
        else { w = v[nx + m->ne + i - m->nactive]; out[nx + m->ne + i - m->nactive] = bv; }
        for (j = 0; j < 4; ++j) if (!m->support[hv[j]]) out[3 * hv[j] + 2] += w * ss->b[4 * i + j];
    }
    for (u = 0; u < m->nv; ++u) for (k = 0; k < 3; ++k) out[3 * u + k] = m->support[u] ? 0 : out[3 * u + k] + delta * v[3 * u + k];
}

/* The solution out of [W + delta I, J^T; J, 0] out = -(gx, gc) (gx NULL: 0), with S = W +
   delta I + mu J^T J factored: S solves the system with -I / mu in the corner, iterative
   refinement removes it, to rounding. Returns the residual relative to the right-hand side's
   (2 if not finite). */
static elastori__r elastori__sparse_start_kkt_solve(elastori_model *m, elastori__sparse_start *ss, elastori__r delta, elastori__r mu,
                                                    const elastori__r *gx, const elastori__r *gc, elastori__r *out) {
    int nx = ss->nx, n = nx + ss->nc, i, k;
    elastori__r r0 = 0, rn = 0, prev = 0;
    for (i = 0; i < n; ++i) {
        ss->s[i] = i < nx ? (gx ? -gx[i] : 0) : -gc[i - nx];
        if (ELASTORI_FABS(ss->s[i]) > r0) r0 = ELASTORI_FABS(ss->s[i]);
    }
    memset(out, 0, (size_t)n * sizeof(elastori__r));
    for (k = 0; k < 20; ++k) {
        memset(ss->d, 0, (size_t)nx * sizeof(elastori__r));
        memcpy(ss->d + nx, ss->s + nx, (size_t)ss->nc * sizeof(elastori__r));
        elastori__sparse_start_kkt_apply(m, ss, 0, ss->d, ss->wx); /* J^T s_c */
        for (i = 0; i < nx; ++i) ss->d[i] = ss->s[i] + mu * ss->wx[i];
        elastori__sparse_start_solve(m, ss->d, ss->d);
        for (i = 0; i < ss->nc; ++i) ss->d[nx + i] = 0;
        elastori__sparse_start_kkt_apply(m, ss, 0, ss->d, ss->wx); /* J d_x */
        for (i = 0; i < ss->nc; ++i) ss->d[nx + i] = mu * (ss->wx[nx + i] - ss->s[nx + i]);
        for (i = 0; i < n; ++i) out[i] += ss->d[i];
        elastori__sparse_start_kkt_apply(m, ss, delta, out, ss->wx);
        rn = 0;
        for (i = 0; i < n; ++i) {
            ss->s[i] = (i < nx ? (gx ? -gx[i] : 0) : -gc[i - nx]) - ss->wx[i];
            if (ELASTORI_FABS(ss->s[i]) > rn) rn = ELASTORI_FABS(ss->s[i]);
        }
        if (!elastori__finite(rn)) return 2;
        if (rn <= (elastori__r)1e-12 * r0 || (k > 1 && rn > prev / 2)) break;
        prev = rn;
    }
    return r0 > 0 ? rn / r0 : 0;
}

/* The second-order shape by Newton on its KKT conditions, from the augmented Lagrangian's
   iterate (elastori__sparse_start_shape): each step the KKT step with the Lagrangian's Hessian
   shifted until S factors (the inertia correction), then either a full step where the steps
   contract (Newton's region) or a curvilinear Armijo search along (dx, dmultipliers) with a
   second-order correction on the augmented Lagrangian, its penalty rho raised until the step
   descends. Converges quadratically where the augmented Lagrangian's inner minimizations crawl
   (several multiplier updates of 40 steps each on the box pleats). 1 when converged, 0 (the
   iterate then undefined) when a search fails or the steps stay short. */
static int elastori__sparse_start_kkt(elastori_model *m, elastori__sparse_start *ss, elastori__r rho) {
    int nx = ss->nx, n = nx + ss->nc, it, i, short_steps = 0, local = 1;
    elastori__r last = 0, mu, prev_big = 0, tolx = ELASTORI_SQRT(ELASTORI__EPS);
    elastori__sparse_start_merit(m, ss, ss->X, 0);
    elastori__sparse_start_derivatives(m, ss, 0, 0);
    mu = ELASTORI__START_REG * elastori__sparse_start_maxdiag(m);
    for (it = 0; it < (prev_big > 0 ? 4 : 1) * ELASTORI__FLAT_START_KKT; ++it) {
        elastori__r phi0, viol = 0, ybig = 0, cc = 0, A = 0, big = 0, step = 1, refine;
        int soc;
        phi0 = elastori__sparse_start_merit(m, ss, ss->X, rho);
        for (i = 0; i < ss->nc; ++i) { cc += ss->c[i] * ss->c[i]; if (ELASTORI_FABS(ss->c[i]) > viol) viol = ELASTORI_FABS(ss->c[i]); }
        for (i = 0; i < m->nv; ++i) if (ELASTORI_FABS(ss->X[3 * i + 2]) > ybig) ybig = ELASTORI_FABS(ss->X[3 * i + 2]);
        if (!elastori__finite(phi0)) return 0;
        elastori__sparse_start_derivatives(m, ss, mu, 0);
        if (!elastori__sparse_start_factor(m, &last)) return 0;
        refine = elastori__sparse_start_kkt_solve(m, ss, last, mu, ss->G, ss->c, ss->P);
        /* a step the solve does not resolve: converged as far as it resolves if the steps
           were contracting */
        if (!(refine < (elastori__r)1e-3)) return prev_big > 0 && viol <= tolx * (1 + ybig * ybig);
        for (i = 0; i < nx; ++i) if (ELASTORI_FABS(ss->P[i]) > big) big = ELASTORI_FABS(ss->P[i]);
        if (viol <= (elastori__r)1e2 * ELASTORI__EPS * (1 + ybig * ybig) && big <= tolx * (1 + ybig)) {
            for (i = 0; i < n; ++i) ss->X[i] += ss->P[i]; /* the error after it is below rounding */
            elastori__sparse_start_merit(m, ss, ss->X, 0);
            return 1;
        }
        if (local && big <= (elastori__r)1e-3 * (1 + ybig) && (prev_big == 0 || big <= prev_big / 2)) {
            /* Newton's region: full steps (which the merit function's rounding would refuse
               at this size) as long as they halve */
            for (i = 0; i < n; ++i) ss->X[i] += ss->P[i];
            prev_big = big;
            ELASTORI__TRACE(("    kkt %d: |c| %.3e, full step %.3e\n", it, (double)viol, (double)big));
            continue;
        }
        if (prev_big > 0) local = 0;
        /* the merit's slope along P is A - rho |c|^2 (J dx = -c): rho at least 4 A / |c|^2 */
        for (i = 0; i < nx; ++i) A += ss->G[i] * ss->P[i];
        for (i = 0; i < ss->nc; ++i) A += ss->c[i] * ss->P[nx + i];
        if (A > rho * cc / 2) {
            if (!(cc > 0)) return 0;
            rho = 4 * A / cc > 2 * rho ? 4 * A / cc : 2 * rho;
            phi0 = elastori__sparse_start_merit(m, ss, ss->X, rho);
        }
        /* the second-order correction P2: c(X + P), the constraints' curvature along the step,
           taken out by the same KKT matrix; the search is along X + t P + t^2 P2 */
        for (i = 0; i < n; ++i) ss->T[i] = ss->X[i] + ss->P[i];
        elastori__sparse_start_merit(m, ss, ss->T, rho);
        soc = elastori__sparse_start_kkt_solve(m, ss, last, mu, NULL, ss->c, ss->P2) < (elastori__r)1e-3;
        for (;;) {
            for (i = 0; i < n; ++i) ss->T[i] = ss->X[i] + step * ss->P[i] + (soc && i < nx ? step * step * ss->P2[i] : 0);
            if (elastori__sparse_start_merit(m, ss, ss->T, rho) <= phi0 + (elastori__r)1e-4 * step * (A - rho * cc)) break;
            step /= 2;
            if (step < (elastori__r)1e-3) return 0;
        }
        short_steps = step < (elastori__r)0.25 ? short_steps + 1 : 0;
        if (short_steps == 3) return 0;
        memcpy(ss->X, ss->T, (size_t)n * sizeof(elastori__r));
        ELASTORI__TRACE(("    kkt %d: phi %.9e, |c| %.3e, rho %.3g, step %.3g, shift %.3g, refinement %.1e\n", it, (double)phi0,
                         (double)viol, (double)rho, (double)step, (double)last, (double)refine));
    }
    return 0;
}

/* Minimizes the augmented Lagrangian for the current multipliers and mu from ss->X, until a
   step is below tol relative to X: Newton with the energy's factor of the Hessian shifted until
   it factors, and an Armijo search. */
static void elastori__sparse_start_inner(elastori_model *m, elastori__sparse_start *ss, elastori__r mu, elastori__r tol) {
    int it, i, n3 = ss->nx;
    elastori__r last = 0; /* the last step's shift: the next tries a quarter of it first */
    memcpy(ss->T + n3, ss->X + n3, (size_t)ss->nc * sizeof(elastori__r));
    for (it = 0; it < ELASTORI__FLAT_START_INNER; ++it) {
        elastori__r L0, slope = 0, step = 1, big = 0, xbig = 0;
        L0 = elastori__sparse_start_merit(m, ss, ss->X, mu);
        elastori__sparse_start_derivatives(m, ss, mu, mu);
        for (i = 0; i < n3; ++i) ss->wx[i] = -ss->G[i];
        if (!elastori__sparse_start_factor(m, &last)) return;
        elastori__sparse_start_solve(m, ss->wx, ss->P);
        for (i = 0; i < n3; ++i) slope += ss->G[i] * ss->P[i];
        for (;;) { /* Armijo */
            for (i = 0; i < n3; ++i) ss->T[i] = ss->X[i] + step * ss->P[i];
            if (elastori__sparse_start_merit(m, ss, ss->T, mu) <= L0 + (elastori__r)1e-4 * step * slope) break;
            step /= 2;
            if (step < (elastori__r)1e-12) { elastori__sparse_start_merit(m, ss, ss->X, mu); return; }
        }
        for (i = 0; i < n3; ++i) {
            if (ELASTORI_FABS(step * ss->P[i]) > big) big = ELASTORI_FABS(step * ss->P[i]);
            ss->X[i] = ss->T[i];
            if (ELASTORI_FABS(ss->X[i]) > xbig) xbig = ELASTORI_FABS(ss->X[i]);
        }
        if (big <= tol * (1 + xbig)) break;
    }
    elastori__sparse_start_merit(m, ss, ss->X, mu);
}

/* The second-order shape and its multipliers by the augmented Lagrangian (as the dense start's
   elastori__flat_start_shape), finished by Newton on the KKT conditions from the first
   multiplier update on which that converges (a failed try puts the iterate back); 0 if
   neither converged. */
static int elastori__sparse_start_shape(elastori_model *m, elastori__sparse_start *ss) {
    elastori__r mu = 0, viol = 0, xbig = 0;
    int outer, k, i;
    memset(ss->X, 0, (size_t)(ss->nx + ss->nc) * sizeof(elastori__r));
    for (outer = 0; outer <= ELASTORI__FLAT_START_OUTER; ++outer) {
        /* the inner minimizations as accurate as the multipliers are (the last violation), down
           to rounding at the end */
        elastori__r tol = outer == 0 ? (elastori__r)1e-2 : viol;
        if (tol > (elastori__r)1e-2) tol = (elastori__r)1e-2;
        if (tol < (elastori__r)1e2 * ELASTORI__EPS) tol = (elastori__r)1e2 * ELASTORI__EPS;
        elastori__sparse_start_inner(m, ss, mu, tol);
        viol = 0; xbig = 0;
        for (k = 0; k < ss->nc; ++k) if (ELASTORI_FABS(ss->c[k]) > viol) viol = ELASTORI_FABS(ss->c[k]);
        for (i = 0; i < m->nv; ++i) if (ELASTORI_FABS(ss->X[3 * i + 2]) > xbig) xbig = ELASTORI_FABS(ss->X[3 * i + 2]);
        if (!elastori__finite(viol) || !elastori__finite(xbig)) return 0;
        ELASTORI__TRACE(("  sparse second-order start: mu %.3g, |R u + q| %.3e, |y| %.3e\n", (double)mu, (double)viol, (double)xbig));
        if (viol <= (elastori__r)1e2 * ELASTORI__EPS * (1 + xbig * xbig)) {
            for (k = 0; k < ss->nc; ++k) ss->lam[k] += mu * ss->c[k];
            return 1;
        }
        if (mu == 0) mu = 1 / viol;
        else {
            for (k = 0; k < ss->nc; ++k) ss->lam[k] += mu * ss->c[k];
            memcpy(ss->keep, ss->X, (size_t)(ss->nx + ss->nc) * sizeof(elastori__r));
            if (elastori__sparse_start_kkt(m, ss, mu)) return 1;
            memcpy(ss->X, ss->keep, (size_t)(ss->nx + ss->nc) * sizeof(elastori__r));
            elastori__sparse_start_merit(m, ss, ss->X, mu);
            mu *= 4;
        }
    }
    return 0;
}

/* From the flat sheet: the sparse second-order shape, written into m->z as the dense start's
   state is (x + u + y n, w = scale lambda / l0, rigid moments -scale nu), then the energy's
   Newton. Scratch: the vectors of the stepping loop and of the energy Cholesky. CONVERGED, or
   the flat state put back. */
static elastori_status elastori__sparse_second_order_start(elastori_model *m, const elastori_settings *s, elastori_info *info) {
    elastori__sparse_start ss;
    elastori_status st = ELASTORI_STATUS_STALLED;
    int ok = 1, i, j, u, k, e;
    memcpy(m->vc.keep, m->z, (size_t)m->n * sizeof(elastori__r));
    ss.nx = 3 * m->nv; ss.nc = m->ne + m->nrigid;
    ss.X = m->vc.dz; ss.G = m->z_trial; ss.T = m->d0; ss.P = m->dz;
    ss.lam = ss.X + ss.nx; ss.nu = ss.lam + m->ne; ss.c = m->vc.rfull; ss.cr = ss.c + m->ne;
    ss.s = m->vc.rho; ss.d = m->vc.keep + m->n; ss.wx = m->vc.acc_rows; ss.keep = m->r; ss.P2 = m->r_trial; ss.b = m->vc.hb;
    elastori__release_supports(m, 1);
    for (u = 0; u < m->nv; ++u) if ((m->support[u] != 0) != (m->anchor_of[u] >= 0)) ok = 0;
    ok = ok && elastori__sheet_plane(m, m->z, ss.nrm, ss.e1, ss.e2);
    if (ok) {
        for (i = 0; i < m->nactive + m->nrigid; ++i) {
            int h = i < m->nactive ? m->active[i] : m->rigid[i - m->nactive];
            elastori__r gr[12];
            elastori__hinge_derivatives(m->z, m->hinge[h].v, gr, NULL);
            for (j = 0; j < 4; ++j) ss.b[4 * i + j] = elastori__dot(gr + 3 * j, ss.nrm);
        }
        ok = elastori__sparse_start_shape(m, &ss);
    }
    if (ok) {
        for (u = 0; u < m->nv; ++u)
            if (!m->support[u])
                for (k = 0; k < 3; ++k)
                    m->z[3 * u + k] += ss.X[3 * u] * ss.e1[k] + ss.X[3 * u + 1] * ss.e2[k] + ss.X[3 * u + 2] * ss.nrm[k];
        for (e = 0; e < m->ne; ++e) m->z[3 * m->nv + e] = m->scale * ss.lam[e] / m->l0[e];
        for (i = 0; i < m->nrigid; ++i) m->z[3 * m->nv + m->ne + i] = -m->scale * ss.nu[i];
        elastori__accept_angles(m);
    }
    elastori__release_supports(m, 0);
    if (ok) st = elastori__energy_newton(m, s, info);
    ELASTORI__TRACE(("sparse second-order start: %s, %s\n", ok ? "shape found" : "no shape", elastori_status_string(st)));
    if (st != ELASTORI_STATUS_CONVERGED) {
        memcpy(m->z, m->vc.keep, (size_t)m->n * sizeof(elastori__r));
        elastori__accept_angles(m);
    }
    elastori__drop_kept_factor(m);
    return st;
}

/* The flat state (slot 0) and a start's equilibrium (slot 1), in the dense start's scratch or
   the energy Cholesky's. */
static elastori__r *elastori__start_keep(elastori_model *m, int slot) {
    return m->fs ? elastori__flat_start_keep(m, slot) : m->vc.keep + (size_t)slot * (size_t)m->n;
}

/* Creases turned against their rest angle (a mountain folded as a valley or back). */
static int elastori__wrong_signs(const elastori_model *m) {
    int i, count = 0;
    for (i = 0; i < m->nactive; ++i) {
        int h = m->active[i];
        elastori__r rest = m->edge_rest[m->hinge[h].edge];
        if (m->edge_kind[m->hinge[h].edge] == ELASTORI_EDGE_CREASE && ELASTORI_FABS(rest) > (elastori__r)1e-9 && m->rho[h] * rest < 0)
            count++;
    }
    return count;
}

/* The stages of stiff bars from the current state, trying the exact model after each stage
   from ELASTORI__KAPPA_EXACT on: CONVERGED once the exact model has converged. */
static elastori_status elastori__descend_stages(elastori_model *m, const elastori_settings *s, elastori_info *info) {
    elastori__r kappa, stage_tol = (elastori__r)1e-2 * ELASTORI_SQRT(s->tolerance);
    elastori_status st = ELASTORI_STATUS_STALLED;
    if (stage_tol < s->tolerance) stage_tol = s->tolerance;
    for (kappa = ELASTORI__KAPPA_FIRST; kappa <= ELASTORI__KAPPA_LAST; kappa *= 10) {
        elastori__release_supports(m, 1);
        m->soft = 1 / (kappa * m->scale);
        elastori__drop_kept_factor(m);
        st = elastori__descend_soft(m, s, stage_tol, ELASTORI__DESCENT_STEPS, info);
        elastori__release_supports(m, 0);
        m->soft = 0;
        elastori__drop_kept_factor(m);
        ELASTORI__TRACE(
            ("stage kappa %.0e: %s, energy %.6e\n", (double)kappa, elastori_status_string(st), (double)elastori_bending_energy(m)));
        if (st != ELASTORI_STATUS_CONVERGED) break;
        if (kappa >= ELASTORI__KAPPA_EXACT) {
            st = elastori__try_exact_fold(m, s, info);
            ELASTORI__TRACE(("  exact from kappa %.0e: %s\n", (double)kappa, elastori_status_string(st)));
            if (st == ELASTORI_STATUS_CONVERGED || st == ELASTORI_STATUS_NON_FINITE) return st;
        }
    }
    return st == ELASTORI_STATUS_CONVERGED ? ELASTORI_STATUS_STALLED : st;
}

/* Equilibrium of the current rest angles. From a folded state, Newton on the exact model first
   (it converges from a state a small step away). From the flat sheet, the second-order start
   (when its scratch is reserved): kept if every crease turns the way its rest angle asks.
   Otherwise (dense start) the stages of stiff bars, from the state before; of the two
   equilibria the one with fewer creases on the wrong side is kept. */
static elastori_status elastori__descend(elastori_model *m, const elastori_settings *s, elastori_info *info) {
    elastori_status st;
    int start_wrong = -1; /* creases on the wrong side at the second-order start's equilibrium; -1: none */
    if (!elastori__is_flat(m)) {
        /* the back-end's Newton first, unless the last step needed the equilibrated one */
        if (m->fs && m->fs_prefer) {
            st = elastori__try_equilibrated(m, s, info);
            if (st == ELASTORI_STATUS_CONVERGED || st == ELASTORI_STATUS_NON_FINITE) return st;
        }
        st = elastori__try_exact_fold(m, s, info);
        if (elastori__unfinished(st) && elastori__vchol_usable(m) && !(m->fold_may_halve && !m->fs))
            st = elastori__try_exact(m, s, info); /* an unstable branch, at the smallest step */
        if (st == ELASTORI_STATUS_CONVERGED || st == ELASTORI_STATUS_NON_FINITE) { m->fs_prefer = 0; return st; }
        if (m->fs && !m->fs_prefer) {
            st = elastori__try_equilibrated(m, s, info);
            m->fs_prefer = st == ELASTORI_STATUS_CONVERGED;
            if (st == ELASTORI_STATUS_CONVERGED || st == ELASTORI_STATUS_NON_FINITE) return st;
        }
        /* large sheets (the energy Cholesky, no dense start): a smaller continuation step before
           the stages, which cost tens of Newton steps (BoxPleatPyramid: 187 for a failed step,
           where the halved one took 4). (On small sheets the stages find the stable branch:
           MIT_snowflake halved instead ends unstable.) */
        if (m->fold_may_halve && !m->fs && elastori__vchol_usable(m)) return ELASTORI_STATUS_STALLED;
    } else if (m->fs || elastori__vchol_usable(m)) {
        st = m->fs ? elastori__second_order_start(m, s, info) : elastori__sparse_second_order_start(m, s, info);
        if (st == ELASTORI_STATUS_CONVERGED) {
            start_wrong = elastori__wrong_signs(m);
            /* the descent from flat, for fewer creases on the wrong side: on the small sheets of
               the dense start only (on the box pleats it cost 35 s a first step and converged
               in none) */
            if (start_wrong == 0 || !m->fs) return st;
            memcpy(elastori__start_keep(m, 1), m->z, (size_t)m->n * sizeof(elastori__r));
            memcpy(m->z, elastori__start_keep(m, 0), (size_t)m->n * sizeof(elastori__r));
            elastori__accept_angles(m);
            elastori__drop_kept_factor(m);
        }
    }
    st = elastori__descend_stages(m, s, info);
    if (start_wrong >= 0 && (st != ELASTORI_STATUS_CONVERGED || elastori__wrong_signs(m) > start_wrong)) {
        memcpy(m->z, elastori__start_keep(m, 1), (size_t)m->n * sizeof(elastori__r));
        elastori__accept_angles(m);
        elastori__drop_kept_factor(m);
        elastori__residual_at(m, m->z, m->r, m->d0);
        elastori__measure(m, m->r, info);
        st = ELASTORI_STATUS_CONVERGED;
    }
    return st;
}

/* ---------------------------------------------------------------------------------------- */
/* Folding: the rigid state of targets that close                                           */
/* ---------------------------------------------------------------------------------------- */

/* Places the wing d of hinge (a, b, c, d) from a, b, c so that the hinge's fold angle is rho:
   with e the unit edge, p the unit in-plane direction from the edge towards c and n = e x p,
   d = a + alpha e + beta (-cos(rho) p + sin(rho) n), (alpha, beta) d's flat coordinates from
   the rest lengths. (elastori__fold_angle of the result is rho: its n1 is along n and its n2
   along cos(rho) n + sin(rho) p.) */
static void elastori__place_wing(const elastori__r *a, const elastori__r *b, const elastori__r *c, elastori__r lab, elastori__r lad,
                                 elastori__r lbd, elastori__r rho, elastori__r *d) {
    elastori__r e[3], p[3], n[3], el, pe, pl, alpha, beta2, beta, cr = ELASTORI_COS(rho), sr = ELASTORI_SIN(rho);
    int k;
    elastori__sub(e, b, a);
    el = elastori__norm3(e);
    for (k = 0; k < 3; ++k) e[k] /= el;
    elastori__sub(p, c, a);
    pe = elastori__dot(p, e);
    for (k = 0; k < 3; ++k) p[k] -= pe * e[k];
    pl = elastori__norm3(p);
    for (k = 0; k < 3; ++k) p[k] /= pl;
    elastori__cross(n, e, p);
    alpha = (lad * lad - lbd * lbd + lab * lab) / (2 * lab);
    beta2 = lad * lad - alpha * alpha;
    beta = beta2 > 0 ? ELASTORI_SQRT(beta2) : 0;
    for (k = 0; k < 3; ++k) d[k] = a[k] + alpha * e[k] + beta * (-cr * p[k] + sr * n[k]);
}

/* When every hinge can sit at its rest angle at once (the targets close at every vertex, as a
   FOLD file's fully folded angles do), that state has zero energy: the global minimum, and the
   end of every folding path that reaches the targets. It is built triangle by triangle across
   the hinges from the triangle nearest the centroid, which keeps its current place, into z_out
   (n reals; force densities, reactions and moments 0). Returns 0 when some vertex is out of
   reach of the hinges. */
#define ELASTORI__UNPLACED ((elastori__r)1e30) /* a vertex not placed yet (internal coordinates are O(1)) */
static int elastori__rigid_state(const elastori_model *m, elastori__r *z_out) {
    elastori__r centre[3] = {0, 0, 0}, best = -1;
    int v, h, h0 = -1, k, grew;
    if (m->nh == 0) return 0;
    for (v = 0; v < m->nv; ++v)
        for (k = 0; k < 3; ++k) centre[k] += m->z[3 * v + k] / (elastori__r)m->nv;
    for (h = 0; h < m->nh; ++h) {
        const int *hv = m->hinge[h].v;
        elastori__r d2 = 0;
        for (k = 0; k < 3; ++k) {
            elastori__r c = (m->z[3 * hv[0] + k] + m->z[3 * hv[1] + k] + m->z[3 * hv[2] + k]) / 3 - centre[k];
            d2 += c * c;
        }
        if (best < 0 || d2 < best) { best = d2; h0 = h; }
    }
    for (v = 0; v < 3 * m->nv; ++v) z_out[v] = ELASTORI__UNPLACED;
    memset(z_out + 3 * m->nv, 0, (size_t)(m->n - 3 * m->nv) * sizeof(elastori__r));
    for (k = 0; k < 3; ++k) memcpy(z_out + 3 * m->hinge[h0].v[k], m->z + 3 * m->hinge[h0].v[k], 3 * sizeof(elastori__r));
    /* sweeps over the hinges until none places a new wing (a grid needs about its diameter) */
    do {
        grew = 0;
        for (h = 0; h < m->nh; ++h) {
            const int *hv = m->hinge[h].v;
            int e = m->hinge[h].edge, a = hv[0], b = hv[1], c = hv[2], d = hv[3];
            elastori__r rho = m->edge_rest[e];
            int have_c = z_out[3 * c] != ELASTORI__UNPLACED, have_d = z_out[3 * d] != ELASTORI__UNPLACED;
            if (have_c == have_d || z_out[3 * a] == ELASTORI__UNPLACED || z_out[3 * b] == ELASTORI__UNPLACED) continue;
            if (have_c)
                elastori__place_wing(z_out + 3 * a, z_out + 3 * b, z_out + 3 * c, m->l0[e], m->l0[elastori_find_edge(m, a, d)],
                                     m->l0[elastori_find_edge(m, b, d)], rho, z_out + 3 * d);
            else /* the hinge seen from d's side, (b, a, d, c), has the same fold angle */
                elastori__place_wing(z_out + 3 * b, z_out + 3 * a, z_out + 3 * d, m->l0[e], m->l0[elastori_find_edge(m, b, c)],
                                     m->l0[elastori_find_edge(m, a, c)], rho, z_out + 3 * c);
            grew = 1;
        }
    } while (grew);
    for (v = 0; v < m->nv; ++v)
        if (z_out[3 * v] == ELASTORI__UNPLACED) return 0;
    return 1;
}

/* Makes the rigid state of the current rest angles the model's state when it is an
   equilibrium to the tolerance (every length, anchor and hinge where it belongs); otherwise
   puts back the state, which z_keep holds, and returns 0. Scratch: z_trial (the candidate),
   z_prev (the angles' references). */
static int elastori__try_rigid_state(elastori_model *m, const elastori_settings *s, elastori_info *info) {
    int e, i, h;
    if (!elastori__rigid_state(m, m->z_trial)) return 0;
    for (e = 0; e < m->ne; ++e) { /* lengths first: a gap in the closure shows there, cheaply */
        elastori__r dv[3], len;
        elastori__sub(dv, m->z_trial + 3 * m->edge_v[2 * e + 1], m->z_trial + 3 * m->edge_v[2 * e]);
        len = elastori__norm3(dv);
        if (!(ELASTORI_FABS(len - m->l0[e]) <= s->tolerance * m->l0[e])) return 0;
    }
    for (h = 0; h < m->nh; ++h) m->z_prev[h] = m->rho[h];
    memcpy(m->z, m->z_trial, (size_t)m->n * sizeof(elastori__r));
    for (i = 0; i < m->nactive + m->nrigid; ++i) {
        h = i < m->nactive ? m->active[i] : m->rigid[i - m->nactive];
        m->rho[h] = elastori__fold_angle(m->z, m->hinge[h].v, m->edge_rest[m->hinge[h].edge]);
    }
    elastori__drop_kept_factor(m);
    elastori__residual_at(m, m->z, m->r, m->d0);
    elastori__measure(m, m->r, info);
    if (elastori__converged(m, info, s->tolerance)) return 1;
    memcpy(m->z, m->z_keep, (size_t)m->n * sizeof(elastori__r));
    for (h = 0; h < m->nh; ++h) m->rho[h] = m->z_prev[h];
    return 0;
}

/* The largest change of a hinge's angle from state z_from to the current one (radians). A
   continuation step that turns a hinge much further than its rest angle moved has jumped to
   another branch (through a bifurcation, often through the sheet itself). */
static elastori__r elastori__largest_turn(const elastori_model *m, const elastori__r *z_from) {
    elastori__r big = 0;
    int i;
    for (i = 0; i < m->nactive; ++i) {
        int h = m->active[i];
        elastori__r d = ELASTORI_FABS(m->rho[h] - elastori__fold_angle(z_from, m->hinge[h].v, m->rho[h]));
        if (d > big) big = d;
    }
    return big;
}

/* The guess for the step after the one that left the flat sheet (z_prev flat, z_keep the first
   state, g the ratio of the new percentage's distance from flat to the first's): the second-order
   start's expansion, out of the plane by g, in the plane by g^2 (the lengths' second-order
   terms), force densities and the rest by g. The secant, linear in everything, errs by the step's
   size in the plane (hyparsix: from its guess the step failed twice, 180 Newton iterations; from
   this one it converges at once). */
static void elastori__predict_off_flat(elastori_model *m, elastori__r g) {
    elastori__r nrm[3], e1[3], e2[3], in_plane = g * g;
    int v, k, i;
    if (!elastori__sheet_plane(m, m->z_prev, nrm, e1, e2)) { nrm[0] = nrm[1] = nrm[2] = 0; in_plane = g; } /* no plane: the secant */
    for (v = 0; v < m->nv; ++v) {
        elastori__r d[3], out;
        elastori__sub(d, m->z_keep + 3 * v, m->z_prev + 3 * v);
        out = elastori__dot(d, nrm);
        for (k = 0; k < 3; ++k) m->z[3 * v + k] = m->z_prev[3 * v + k] + in_plane * (d[k] - out * nrm[k]) + g * out * nrm[k];
    }
    for (i = 3 * m->nv; i < m->n; ++i) m->z[i] = m->z_prev[i] + g * (m->z_keep[i] - m->z_prev[i]);
    elastori__accept_angles(m);
}

#define ELASTORI__JUMP_SLACK 0.35f /* radians (20 degrees) a step may turn a hinge beyond twice its rest angle's change */

ELASTORI_DEF elastori_result elastori_actuate(elastori_model *m, const elastori_real *target_deg, const unsigned char *has_target,
                                              elastori_real from_percent, elastori_real to_percent, elastori_real max_step_percent,
                                              const elastori_settings *settings, elastori_real *reached_percent, elastori_info *info) {
    elastori__r p = from_percent, prev_p = 0, step, maxstep = max_step_percent > 0 ? max_step_percent : 5, dir;
    elastori_settings s;
    elastori_info local;
    int e, i, factors0, have_prev = 0, left_flat = 0; /* left_flat: z_prev is the flat sheet */
    int kept_negative = -1; /* negative curvature of the state kept (-1: the back-end cannot tell) */
    elastori_result res;
    if (!m || !target_deg)
        return m ? elastori__model_fail(m, ELASTORI_ERROR_INVALID_ARGUMENT, "actuate: target_deg is NULL")
                 : ELASTORI_ERROR_INVALID_ARGUMENT;
    if (!info) info = &local;
    memset(info, 0, sizeof *info);
    info->negative_curvature = -1;
    if (!elastori__finite(from_percent) || !elastori__finite(to_percent) || !elastori__finite(maxstep))
        return elastori__model_fail(m, ELASTORI_ERROR_NON_FINITE, "actuate: percentages must be finite");
    for (e = 0; e < m->ne; ++e)
        if ((!has_target || has_target[e]) && !elastori__finite(target_deg[e]))
            return elastori__model_fail(m, ELASTORI_ERROR_NON_FINITE, "actuate: target of edge %d is not finite", e);
    res = elastori__check_settings(m, settings);
    if (res != ELASTORI_OK) return res;
    s = elastori__settings(settings);
    elastori__apply_scale(m, s.force_density_scale);
    m->cg.iterations_cap = s.max_iterations;
    m->clock = NULL;
    m->singular_drag = 0; /* folding leaves the state's singular roots */
    factors0 = m->factor_count;
    dir = to_percent >= from_percent ? 1 : -1;
    step = maxstep;
    if (reached_percent) *reached_percent = p;
    memcpy(m->z_keep, m->z, (size_t)m->n * sizeof(elastori__r));
    m->prox_next = ELASTORI__PROX_START * m->scale;
    m->newton_shift = 0;
    m->fs_prefer = 0;
    info->status = ELASTORI_STATUS_CONVERGED;
    if (to_percent != from_percent) { /* targets that close: their rigid state, directly */
        elastori__set_rest_fraction(m, target_deg, has_target, to_percent);
        if (elastori__try_rigid_state(m, &s, info)) {
            p = to_percent;
            if (reached_percent) *reached_percent = p;
        } else {
            elastori__set_rest_fraction(m, target_deg, has_target, p);
        }
    }
    while ((to_percent - p) * dir > 0) {
        elastori__r next = p + dir * step;
        int from_flat = elastori__is_flat(m);
        if ((to_percent - next) * dir < 0) next = to_percent;
        elastori__set_rest_fraction(m, target_deg, has_target, next);
        if (have_prev && left_flat) {
            elastori__predict_off_flat(m, (next - prev_p) / (p - prev_p));
        } else if (have_prev) { /* secant predictor along the path */
            elastori__r f = (next - p) / (p - prev_p);
            for (i = 0; i < m->n; ++i) m->z[i] = m->z_keep[i] + f * (m->z_keep[i] - m->z_prev[i]);
            elastori__accept_angles(m);
        }
        m->fold_may_halve = step / 2 >= maxstep / 64;
        info->status = elastori__descend(m, &s, info);
        m->fold_may_halve = 0;
        if (info->status == ELASTORI_STATUS_CONVERGED) {
            elastori__r moved = 0;
            for (e = 0; e < m->ne; ++e)
                if ((!has_target || has_target[e]) &&
                    ELASTORI_FABS(target_deg[e]) * ELASTORI_FABS(next - p) / 100 / (elastori__r)ELASTORI__DEG > moved)
                    moved = ELASTORI_FABS(target_deg[e]) * ELASTORI_FABS(next - p) / 100 / (elastori__r)ELASTORI__DEG;
            if (elastori__largest_turn(m, m->z_keep) > 2 * moved + ELASTORI__JUMP_SLACK) {
                info->status = ELASTORI_STATUS_STALLED; /* undone below: a smaller step, or none */
                have_prev = 0;
            } else {
                /* from a stable state to an unstable one: past a bifurcation onto another branch
                   (the dense waterbomb at 45 -> 50 %) unless a smaller step stays stable; at the
                   smallest step the stable branch has ended (a limit point) and the fold goes on */
                int negative = elastori__negative_curvature(m);
                if (kept_negative == 0 && negative > 0 && step / 2 >= maxstep / 64) info->status = ELASTORI_STATUS_STALLED;
                else kept_negative = negative;
            }
        }
        ELASTORI__TRACE(("actuate %.4g -> %.4g: %s, %d Newton iterations so far, %d factorizations\n", (double)p, (double)next,
                         elastori_status_string(info->status), info->newton_iterations, m->factor_count - factors0));
        if (info->status == ELASTORI_STATUS_CONVERGED) {
            memcpy(m->z_prev, m->z_keep, (size_t)m->n * sizeof(elastori__r));
            prev_p = p;
            have_prev = 1;
            left_flat = from_flat;
            p = next;
            memcpy(m->z_keep, m->z, (size_t)m->n * sizeof(elastori__r));
            if (reached_percent) *reached_percent = p;
            step = step * 3 / 2 > maxstep ? maxstep : step * 3 / 2;
        } else {
            /* undo the step and try a smaller one */
            memcpy(m->z, m->z_keep, (size_t)m->n * sizeof(elastori__r));
            elastori__accept_angles(m);
            elastori__drop_kept_factor(m);
            elastori__set_rest_fraction(m, target_deg, has_target, p);
            step /= 2;
            if (step < maxstep / 64) break;
        }
    }
    if (info->status != ELASTORI_STATUS_CONVERGED) { /* info of the state kept */
        elastori__residual_at(m, m->z, m->r, m->d0);
        elastori__measure(m, m->r, info);
    }
    info->negative_curvature = elastori__negative_curvature(m);
    info->factorizations = m->factor_count - factors0;
    return ELASTORI_OK;
}

/* The product of R_z(sector) R_x(fold) around vertex v, walking the triangles in their
   orientation; returns |product - I|, or -1 when v is on the boundary or has a crease with no
   angle. The walk uses the hinges' wings: the triangle (v, a, next) follows spoke a. */
static elastori__r elastori__vertex_closure(const elastori_model *m, int v, const elastori_real *target_deg,
                                            const unsigned char *has_target, elastori__r fraction) {
    elastori__r M[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, err = 0;
    int deg = m->vedge_start[v + 1] - m->vedge_start[v], e0, first, a, steps, i, j, k;
    if (deg < 3) return -1;
    e0 = m->vedge[m->vedge_start[v]];
    first = a = m->edge_v[2 * e0] == v ? m->edge_v[2 * e0 + 1] : m->edge_v[2 * e0];
    for (steps = 0; steps < deg; ++steps) {
        int e = elastori_find_edge(m, v, a), h, b, eb, ab;
        elastori__r rho, la, lb, lab, c, sn, T[9], R[9];
        if (e < 0 || (h = m->edge_hinge[e]) < 0) return -1;
        if (!has_target || has_target[e]) rho = fraction * target_deg[e] / ELASTORI__DEG;
        else if (m->edge_kind[e] == ELASTORI_EDGE_CREASE) return -1;
        else rho = 0;
        b = m->hinge[h].v[0] == v ? m->hinge[h].v[2] : m->hinge[h].v[3];
        eb = elastori_find_edge(m, v, b); ab = elastori_find_edge(m, a, b);
        if (eb < 0 || ab < 0) return -1;
        la = m->l0[e]; lb = m->l0[eb]; lab = m->l0[ab];
        c = (la * la + lb * lb - lab * lab) / (2 * la * lb);
        c = c > 1 ? 1 : c < -1 ? -1 : c;
        sn = ELASTORI_SQRT(1 - c * c);
        /* R = R_x(rho) R_z(sector): fold about the spoke, then turn to the next one */
        R[0] = c; R[1] = -sn; R[2] = 0;
        R[3] = ELASTORI_COS(rho) * sn; R[4] = ELASTORI_COS(rho) * c; R[5] = -ELASTORI_SIN(rho);
        R[6] = ELASTORI_SIN(rho) * sn; R[7] = ELASTORI_SIN(rho) * c; R[8] = ELASTORI_COS(rho);
        for (i = 0; i < 3; ++i)
            for (j = 0; j < 3; ++j) {
                T[3 * i + j] = 0;
                for (k = 0; k < 3; ++k) T[3 * i + j] += M[3 * i + k] * R[3 * k + j];
            }
        memcpy(M, T, sizeof M);
        a = b;
        if (steps + 1 < deg && a == first) return -1; /* back too early: not a disc */
    }
    if (a != first) return -1;
    for (i = 0; i < 9; ++i) err += (M[i] - (i % 4 == 0)) * (M[i] - (i % 4 == 0));
    return ELASTORI_SQRT(err);
}

ELASTORI_DEF elastori_result elastori_check_target_closure(const elastori_model *m, const elastori_real *target_deg,
                                                           const unsigned char *has_target, elastori_real percent,
                                                           elastori_real tolerance, elastori_closure *out) {
    int v, e;
    elastori__r tol = tolerance > 0 ? tolerance : (elastori__r)1e-3;
    if (!m || !target_deg || !out || !elastori__finite(percent) || !elastori__finite(tolerance)) return ELASTORI_ERROR_INVALID_ARGUMENT;
    for (e = 0; e < m->ne; ++e)
        if ((!has_target || has_target[e]) && !elastori__finite(target_deg[e])) return ELASTORI_ERROR_NON_FINITE;
    out->checked = out->open = 0; out->worst_vertex = -1; out->worst_error = 0;
    for (v = 0; v < m->nv; ++v) {
        elastori__r err = elastori__vertex_closure(m, v, target_deg, has_target, percent / 100);
        if (err < 0) continue;
        out->checked++;
        if (err > tol) out->open++;
        if (out->worst_vertex < 0 || err > out->worst_error) { out->worst_vertex = v; out->worst_error = err; }
    }
    return ELASTORI_OK;
}

/* ---------------------------------------------------------------------------------------- */
/* Results in the caller's units                                                             */
/* ---------------------------------------------------------------------------------------- */

ELASTORI_DEF void elastori_get_positions(const elastori_model *m, elastori_real *xyz) {
    int i;
    if (!m || !xyz) return;
    for (i = 0; i < 3 * m->nv; ++i) xyz[i] = m->z[i] * m->lbar + m->origin[i % 3];
}

/* w = w_internal kref / (s lbar^2) */
ELASTORI_DEF void elastori_get_force_densities(const elastori_model *m, elastori_real *w) {
    int e;
    if (!m || !w) return;
    for (e = 0; e < m->ne; ++e) w[e] = m->z[3 * m->nv + e] * m->kref / (m->scale * m->lbar * m->lbar);
}

ELASTORI_DEF void elastori_get_axial_forces(const elastori_model *m, elastori_real *f) {
    int e;
    if (!m || !f) return;
    elastori_get_force_densities(m, f);
    for (e = 0; e < m->ne; ++e) {
        elastori__r dv[3];
        elastori__sub(dv, m->z + 3 * m->edge_v[2 * e + 1], m->z + 3 * m->edge_v[2 * e]);
        f[e] *= elastori__norm3(dv) * m->lbar;
    }
}

/* R_u = -F_u at supports; F = F_internal kref / (s lbar) */
ELASTORI_DEF void elastori_get_reactions(const elastori_model *m, elastori_real *r) {
    int v, k;
    elastori__r *F;
    if (!m || !r) return;
    F = m->d0; /* workspace, not part of the state */
    elastori__forces(m, m->z, m->scale, F, NULL);
    for (v = 0; v < m->nv; ++v)
        for (k = 0; k < 3; ++k) r[3 * v + k] = m->support[v] ? -F[3 * v + k] * m->kref / (m->scale * m->lbar) : 0;
}

ELASTORI_DEF void elastori_get_fold_angles(const elastori_model *m, elastori_real *deg) {
    int e;
    if (!m || !deg) return;
    for (e = 0; e < m->ne; ++e) {
        int h = m->edge_hinge[e];
        deg[e] = h < 0 ? 0 : elastori__fold_angle(m->z, m->hinge[h].v, m->rho[h]) * ELASTORI__DEG;
    }
}

ELASTORI_DEF elastori_real elastori_bending_energy(const elastori_model *m) { return m ? m->kref * elastori__energy_at(m, m->z) : 0; }

ELASTORI_DEF elastori_result elastori_set_positions(elastori_model *m, const elastori_real *xyz) {
    int i;
    if (!m) return ELASTORI_ERROR_INVALID_ARGUMENT;
    if (!xyz) return elastori__model_fail(m, ELASTORI_ERROR_INVALID_ARGUMENT, "set_positions: xyz is NULL");
    for (i = 0; i < 3 * m->nv; ++i)
        if (!elastori__finite(xyz[i]))
            return elastori__model_fail(m, ELASTORI_ERROR_NON_FINITE, "set_positions: vertex %d is not finite", i / 3);
    for (i = 0; i < 3 * m->nv; ++i) m->z[i] = (xyz[i] - m->origin[i % 3]) / m->lbar;
    m->singular_drag = 0;
    elastori__accept_angles(m);
    return ELASTORI_OK;
}

/* ---------------------------------------------------------------------------------------- */
/* Internal-unit access                                                                      */
/* ---------------------------------------------------------------------------------------- */

ELASTORI_DEF void elastori_get_z(const elastori_model *m, elastori_real *z) {
    if (m && z) memcpy(z, m->z, (size_t)m->n * sizeof(elastori__r));
}

ELASTORI_DEF elastori_result elastori_set_z(elastori_model *m, const elastori_real *z) {
    if (!m || !z) return ELASTORI_ERROR_INVALID_ARGUMENT;
    if (!elastori__all_finite(z, m->n)) return elastori__model_fail(m, ELASTORI_ERROR_NON_FINITE, "set_z: non-finite entry");
    memcpy(m->z, z, (size_t)m->n * sizeof(elastori__r));
    elastori__accept_angles(m);
    return ELASTORI_OK;
}

ELASTORI_DEF elastori_result elastori_residual(elastori_model *m, const elastori_real *z, elastori_real *r) {
    if (!m || !r) return ELASTORI_ERROR_INVALID_ARGUMENT;
    elastori__residual_at(m, z ? z : m->z, r, m->d0);
    return ELASTORI_OK;
}

ELASTORI_DEF elastori_result elastori_jacobian_dense(elastori_model *m, const elastori_real *z, elastori_real *C) {
    int rows, i, j;
    if (!m || !C) return ELASTORI_ERROR_INVALID_ARGUMENT;
    if (!m->qr.CT)
        return elastori__model_fail(m, ELASTORI_ERROR_INVALID_ARGUMENT, "jacobian_dense: needs the dense back-end's storage");
    rows = elastori__rows(m);
    elastori__jacobian_blocks(m, z ? z : m->z);
    elastori__dense_from_blocks(m, m->qr.CT, m->qr.perm);
    for (j = 0; j < rows; ++j)
        for (i = 0; i < m->n; ++i) C[(size_t)i * (size_t)rows + (size_t)j] = m->qr.CT[(size_t)j * (size_t)m->n + (size_t)i];
    return ELASTORI_OK;
}


typedef struct elastori__triplets {
    int *rows, *cols, n, cap;
    elastori__r *vals;
} elastori__triplets;

static void elastori__emit(elastori__triplets *t, int r, int c, elastori__r v) {
    if (v == 0) return;
    if (t->n < t->cap) { t->rows[t->n] = r; t->cols[t->n] = c; t->vals[t->n] = v; }
    t->n++;
}

ELASTORI_DEF int elastori_jacobian_triplets(elastori_model *m, const elastori_real *z, int *rows, int *cols, elastori_real *vals, int cap) {
    elastori__triplets t;
    int u, p, k, l, e, i, q, row = 0;
    if (!m) return 0;
    if (cap < 0 || (cap > 0 && (!rows || !cols || !vals))) return -1;
    t.rows = rows; t.cols = cols; t.vals = vals; t.n = 0; t.cap = cap;
    elastori__jacobian_blocks(m, z ? z : m->z);
    for (u = 0; u < m->nv; ++u) {
        if (m->support[u]) continue;
        for (p = m->nb_start[u]; p < m->nb_start[u + 1]; ++p)
            for (k = 0; k < 3; ++k)
                for (l = 0; l < 3; ++l) elastori__emit(&t, row + k, 3 * m->nb[p] + l, elastori__block_entry(m, p, k, l));
        for (p = m->vedge_start[u]; p < m->vedge_start[u + 1]; ++p) {
            e = m->vedge[p];
            for (k = 0; k < 3; ++k)
                elastori__emit(&t, row + k, 3 * m->nv + e, m->edge_v[2 * e] == u ? m->wvec[3 * e + k] : -m->wvec[3 * e + k]);
        }
        for (i = 0; i < m->nrigid; ++i) {
            const int *hv = m->hinge[m->rigid[i]].v;
            for (q = 0; q < 4; ++q)
                if (hv[q] == u) for (k = 0; k < 3; ++k) elastori__emit(&t, row + k, 3 * m->nv + m->ne + i, m->gvec[12 * i + 3 * q + k]);
        }
        row += 3;
    }
    for (e = 0; e < m->ne; ++e, ++row) {
        elastori__r lv[3];
        elastori__length_gradient(m, e, lv);
        for (k = 0; k < 3; ++k) {
            elastori__emit(&t, row, 3 * m->edge_v[2 * e + 1] + k, lv[k]);
            elastori__emit(&t, row, 3 * m->edge_v[2 * e] + k, -lv[k]);
        }
        if (m->soft != 0) elastori__emit(&t, row, 3 * m->nv + e, -m->soft);
    }
    for (i = 0; i < m->nanchors; ++i)
        for (k = 0; k < 3; ++k, ++row) elastori__emit(&t, row, 3 * m->anchor_vertex[i] + k, 1);
    for (i = 0; i < m->nrigid; ++i, ++row) {
        const int *hv = m->hinge[m->rigid[i]].v;
        for (q = 0; q < 4; ++q)
            for (k = 0; k < 3; ++k) elastori__emit(&t, row, 3 * hv[q] + k, m->gvec[12 * i + 3 * q + k]);
    }
    return t.n;
}

ELASTORI_DEF elastori_result elastori_drag_vector(elastori_model *m, const elastori_settings *settings, elastori_real *d0) {
    elastori_settings s;
    if (!m || !d0) return ELASTORI_ERROR_INVALID_ARGUMENT;
    s = elastori__settings(settings);
    elastori__drag_vector(m, s.max_step / (elastori__r)s.sub_steps, d0);
    return ELASTORI_OK;
}

ELASTORI_DEF elastori_result elastori_project(elastori_model *m, const elastori_settings *settings, const elastori_real *d0,
                                              elastori_real *d) {
    elastori_settings s;
    if (!m || !d0 || !d) return ELASTORI_ERROR_INVALID_ARGUMENT;
    s = elastori__settings(settings);
    elastori__apply_scale(m, s.force_density_scale);
    m->cg.iterations_cap = s.max_iterations;
    if (elastori__factor(m, m->z, s.rank_tolerance) == -2)
        return elastori__model_fail(m, ELASTORI_ERROR_NON_FINITE, "project: the factorization failed");
    elastori__project(m, d0, d, s.linear_tolerance, NULL);
    return ELASTORI_OK;
}

ELASTORI_DEF elastori_result elastori_solve_min_norm(elastori_model *m, const elastori_settings *settings, const elastori_real *b,
                                                     elastori_real *x) {
    elastori_settings s;
    int i, rows;
    if (!m || !b || !x) return ELASTORI_ERROR_INVALID_ARGUMENT;
    s = elastori__settings(settings);
    elastori__apply_scale(m, s.force_density_scale);
    m->cg.iterations_cap = s.max_iterations;
    rows = elastori__rows(m);
    for (i = 0; i < rows; ++i) m->r_trial[i] = -b[i];
    if (elastori__factor(m, m->z, s.rank_tolerance) == -2)
        return elastori__model_fail(m, ELASTORI_ERROR_NON_FINITE, "solve_min_norm: the factorization failed");
    elastori__min_norm(m, m->r_trial, x, s.linear_tolerance, s.linear_tolerance, NULL);
    return ELASTORI_OK;
}

ELASTORI_DEF elastori_result elastori_newton_step(elastori_model *m, const elastori_settings *settings, elastori_real *dz) {
    int i, rows;
    if (!m || !dz) return ELASTORI_ERROR_INVALID_ARGUMENT;
    rows = elastori__rows(m);
    elastori__apply_scale(m, elastori__settings(settings).force_density_scale);
    elastori__residual_at(m, m->z, m->r, m->d0);
    for (i = 0; i < rows; ++i) m->r[i] = -m->r[i];
    return elastori_solve_min_norm(m, settings, m->r, dz);
}


/* ---------------------------------------------------------------------------------------- */
/* I/O: FOLD output                                                                          */
/* ---------------------------------------------------------------------------------------- */
#ifndef ELASTORI_NO_FOLD

typedef struct elastori__out {
    elastori_write_fn write;
    void *user;
    int failed;
    char buf[512];
    size_t len;
} elastori__out;

static void elastori__flush(elastori__out *o) {
    if (!o->failed && o->len && o->write(o->user, o->buf, o->len) != 0) o->failed = 1;
    o->len = 0;
}

static void elastori__put(elastori__out *o, const char *fmt, ...) {
    va_list ap;
    int k;
    char tmp[160];
    va_start(ap, fmt);
    k = vsnprintf(tmp, sizeof tmp, fmt, ap);
    va_end(ap);
    if (k < 0) { o->failed = 1; return; }
    if ((size_t)k >= sizeof tmp) k = (int)sizeof tmp - 1;
    if (o->len + (size_t)k > sizeof o->buf) elastori__flush(o);
    memcpy(o->buf + o->len, tmp, (size_t)k);
    o->len += (size_t)k;
}

static void elastori__put_real(elastori__out *o, const char *sep, elastori__r v) {
    /* shortest round-trip precision of the real type; -0 written as 0. The host's LC_NUMERIC
       may make printf write a decimal comma (GUI toolkits set it): JSON has only '.', so
       whatever printf put between the digits is written as '.' */
    char num[40], *c;
    if (v == 0) v = 0;
#ifdef ELASTORI_FLOAT
    snprintf(num, sizeof num, "%.9g", (double)v);
#else
    snprintf(num, sizeof num, "%.17g", v);
#endif
    for (c = num; *c; ++c)
        if (!((*c >= '0' && *c <= '9') || *c == '-' || *c == '+' || *c == 'e' || *c == 'E')) *c = '.';
    elastori__put(o, "%s%s", sep, num);
}

static void elastori__put_xyz(elastori__out *o, const char *sep, const elastori__r *p) {
    elastori__put_real(o, sep, p[0]);
    elastori__put_real(o, ",", p[1]);
    elastori__put_real(o, ",", p[2]);
}

static const char *elastori__assignment(const elastori_model *m, int e, elastori__r deg) {
    switch (m->edge_kind[e]) {
    case ELASTORI_EDGE_BOUNDARY: return "B";
    case ELASTORI_EDGE_CREASE: return deg > 0 ? "V" : deg < 0 ? "M" : "U";
    default: return "F";
    }
}

static const char *elastori__kind_name(elastori_edge_kind k) {
    switch (k) {
    case ELASTORI_EDGE_BOUNDARY: return "boundary";
    case ELASTORI_EDGE_CREASE: return "crease";
    case ELASTORI_EDGE_BENDING: return "bending";
    case ELASTORI_EDGE_RIGID: return "rigid";
    default: return "default";
    }
}

ELASTORI_DEF elastori_result elastori_fold_write(elastori_model *m, elastori_write_fn write, void *user, const char *creator) {
    elastori__out o;
    elastori__r *F, p[3];
    int v, e, t, k;
    if (!m || !write) return ELASTORI_ERROR_INVALID_ARGUMENT;
    memset(&o, 0, sizeof o);
    o.write = write; o.user = user;
    F = m->d0; /* net internal forces, for the reactions */
    elastori__forces(m, m->z, m->scale, F, NULL);
    elastori__put(&o, "{\n  \"file_spec\": 1.2,\n  \"file_creator\": \"");
    if (creator) {
        const char *c;
        for (c = creator; *c; ++c) elastori__put(&o, (*c == '"' || *c == '\\') ? "\\%c" : ((unsigned char)*c < 32 ? "?" : "%c"), *c);
    } else elastori__put(&o, "elastori");
    elastori__put(&o, "\",\n  \"file_classes\": [\"singleModel\"],\n  \"frame_classes\": [\"foldedForm\"],\n");
    elastori__put(&o, "  \"frame_attributes\": [\"3D\", \"manifold\", \"orientable\"],\n  \"vertices_coords\": [");
    for (v = 0; v < m->nv; ++v) {
        for (k = 0; k < 3; ++k) p[k] = m->z[3 * v + k] * m->lbar + m->origin[k];
        elastori__put_xyz(&o, v ? ",[" : "[", p);
        elastori__put(&o, "]");
    }
    elastori__put(&o, "],\n  \"edges_vertices\": [");
    for (e = 0; e < m->ne; ++e) elastori__put(&o, "%s[%d,%d]", e ? "," : "", m->edge_v[2 * e], m->edge_v[2 * e + 1]);
    elastori__put(&o, "],\n  \"edges_assignment\": [");
    for (e = 0; e < m->ne; ++e) {
        int h = m->edge_hinge[e];
        elastori__r deg = h < 0 ? 0 : elastori__fold_angle(m->z, m->hinge[h].v, m->rho[h]) * ELASTORI__DEG;
        elastori__put(&o, "%s\"%s\"", e ? "," : "", elastori__assignment(m, e, deg));
    }
    elastori__put(&o, "],\n  \"edges_foldAngle\": [");
    for (e = 0; e < m->ne; ++e) {
        int h = m->edge_hinge[e];
        elastori__put_real(&o, e ? "," : "", h < 0 ? 0 : elastori__fold_angle(m->z, m->hinge[h].v, m->rho[h]) * ELASTORI__DEG);
    }
    elastori__put(&o, "],\n  \"faces_vertices\": [");
    for (t = 0; t < m->nt; ++t) elastori__put(&o, "%s[%d,%d,%d]", t ? "," : "", m->tri[3 * t], m->tri[3 * t + 1], m->tri[3 * t + 2]);
    elastori__put(&o, "],\n  \"vertices_elastori:support\": [");
    for (v = 0; v < m->nv; ++v) elastori__put(&o, "%s%s", v ? "," : "", m->support[v] ? "true" : "false");
    elastori__put(&o, "],\n  \"vertices_elastori:anchor\": [");
    for (v = 0; v < m->nv; ++v) {
        int a = m->anchor_of[v];
        if (a < 0) { elastori__put(&o, "%snull", v ? "," : ""); continue; }
        for (k = 0; k < 3; ++k) p[k] = m->anchor_p[3 * a + k] * m->lbar + m->origin[k];
        elastori__put_xyz(&o, v ? ",[" : "[", p);
        elastori__put(&o, "]");
    }
    elastori__put(&o, "],\n  \"vertices_elastori:reaction\": [");
    for (v = 0; v < m->nv; ++v) {
        if (!m->support[v]) { elastori__put(&o, "%snull", v ? "," : ""); continue; }
        for (k = 0; k < 3; ++k) p[k] = -F[3 * v + k] * m->kref / (m->scale * m->lbar);
        elastori__put_xyz(&o, v ? ",[" : "[", p);
        elastori__put(&o, "]");
    }
    elastori__put(&o, "],\n  \"edges_elastori:forceDensity\": [");
    for (e = 0; e < m->ne; ++e) elastori__put_real(&o, e ? "," : "", m->z[3 * m->nv + e] * m->kref / (m->scale * m->lbar * m->lbar));
    elastori__put(&o, "],\n  \"edges_elastori:axialForce\": [");
    for (e = 0; e < m->ne; ++e) {
        elastori__r dv[3];
        elastori__sub(dv, m->z + 3 * m->edge_v[2 * e + 1], m->z + 3 * m->edge_v[2 * e]);
        elastori__put_real(&o, e ? "," : "", m->z[3 * m->nv + e] * m->kref / (m->scale * m->lbar) * elastori__norm3(dv));
    }
    elastori__put(&o, "],\n  \"edges_elastori:stiffness\": [");
    for (e = 0; e < m->ne; ++e) elastori__put_real(&o, e ? "," : "", m->edge_k[e]);
    elastori__put(&o, "],\n  \"edges_elastori:restAngle\": [");
    for (e = 0; e < m->ne; ++e) elastori__put_real(&o, e ? "," : "", m->edge_rest[e] * ELASTORI__DEG);
    elastori__put(&o, "],\n  \"edges_elastori:kind\": [");
    for (e = 0; e < m->ne; ++e) elastori__put(&o, "%s\"%s\"", e ? "," : "", elastori__kind_name(m->edge_kind[e]));
    elastori__put(&o, "]\n}\n");
    elastori__flush(&o);
    return o.failed ? elastori__model_fail(m, ELASTORI_ERROR_INVALID_ARGUMENT, "fold_write: the write callback failed") : ELASTORI_OK;
}
/* ---------------------------------------------------------------------------------------- */
/* I/O: FOLD input                                                                           */
/*   A small JSON reader (strict grammar, depth-limited) that keeps only the FOLD fields the   */
/*   model uses, for one frame; every error names the field, the index and the line.          */
/* ---------------------------------------------------------------------------------------- */

typedef struct elastori__vec {
    void *p;
    size_t n, cap, elem;
} elastori__vec;

typedef struct elastori__json {
    const char *s;
    size_t len, pos;
    int depth;
    const elastori_allocator *al;
    elastori_error *err;
    elastori_result failed;
    char path[96]; /* the field being read, for messages */
} elastori__json;

/* one frame's fields; a field is present when its vector has been started (elem != 0) */
typedef struct elastori__frame {
    elastori__vec coords, coords_dim, edges, assign, angle, angle_set, fsize, fverts, support, anchor, anchor_set, stiff, stiff_set,
        rest, rest_set, kinds;
    int has_inherit, inherit, parent;
    char unit[32];
} elastori__frame;

static void elastori__vec_free(const elastori_allocator *al, elastori__vec *v) {
    if (v->p) al->free(v->p, v->cap * v->elem, al->user);
    v->p = NULL; v->n = v->cap = 0;
}

static int elastori__vec_push(elastori__json *j, elastori__vec *v, const void *x) {
    if (v->n == v->cap) {
        size_t cap = v->cap ? 2 * v->cap : 64;
        void *p;
        if (cap > ((size_t)-1) / v->elem / 2 || cap > (size_t)1 << 31) { j->failed = ELASTORI_ERROR_INVALID_MESH; return 0; }
        p = j->al->alloc(cap * v->elem, j->al->user);
        if (!p) {
            j->failed = ELASTORI_ERROR_OUT_OF_MEMORY;
            elastori__fail(j->err, ELASTORI_ERROR_OUT_OF_MEMORY, "fold: out of memory reading %s", j->path);
            return 0;
        }
        if (v->p) { memcpy(p, v->p, v->n * v->elem); j->al->free(v->p, v->cap * v->elem, j->al->user); }
        v->p = p; v->cap = cap;
    }
    memcpy((char *)v->p + v->n * v->elem, x, v->elem);
    v->n++;
    return 1;
}

static void elastori__where(const elastori__json *j, int *line, int *col) {
    size_t i;
    *line = 1; *col = 1;
    for (i = 0; i < j->pos && i < j->len; ++i) { if (j->s[i] == '\n') { (*line)++; *col = 1; } else (*col)++; }
}

static int elastori__jfail(elastori__json *j, const char *what) {
    int line, col, at_end;
    if (j->failed) return 0;
    while (j->pos < j->len && (j->s[j->pos] == ' ' || j->s[j->pos] == '\t' || j->s[j->pos] == '\n' || j->s[j->pos] == '\r')) j->pos++;
    at_end = j->pos >= j->len; /* a truncated file: say so before what was expected */
    elastori__where(j, &line, &col);
    j->failed = ELASTORI_ERROR_INVALID_MESH;
    elastori__fail(j->err, ELASTORI_ERROR_INVALID_MESH, "fold: %s%s%s%s%s at line %d, column %d", j->path, j->path[0] ? ": " : "",
                   at_end ? "unexpected end of input (" : "", what, at_end ? ")" : "", line, col);
    return 0;
}

static void elastori__ws(elastori__json *j) {
    while (j->pos < j->len && (j->s[j->pos] == ' ' || j->s[j->pos] == '\t' || j->s[j->pos] == '\n' || j->s[j->pos] == '\r')) j->pos++;
}

static int elastori__peek(elastori__json *j) { elastori__ws(j); return j->pos < j->len ? (unsigned char)j->s[j->pos] : -1; }

static int elastori__expect(elastori__json *j, char c) {
    if (elastori__peek(j) != (unsigned char)c) {
        char msg[32];
        snprintf(msg, sizeof msg, "expected '%c'", c);
        return elastori__jfail(j, msg);
    }
    j->pos++;
    return 1;
}

/* A JSON string into buf (truncated to cap - 1; escapes other than \" \\ \/ kept literally). */
static int elastori__jstring(elastori__json *j, char *buf, size_t cap) {
    size_t k = 0;
    if (!elastori__expect(j, '"')) return 0;
    while (j->pos < j->len && j->s[j->pos] != '"') {
        char c = j->s[j->pos++];
        if ((unsigned char)c < 32) return elastori__jfail(j, "control character in a string");
        if (c == '\\') {
            if (j->pos >= j->len) break;
            c = j->s[j->pos++];
            if (c == 'u') { /* four hex digits; the code point is kept as '?' (no field needs it) */
                int h;
                if (j->pos + 4 > j->len) break;
                for (h = 0; h < 4; ++h) {
                    char x = j->s[j->pos + (size_t)h];
                    if (!((x >= '0' && x <= '9') || (x >= 'a' && x <= 'f') || (x >= 'A' && x <= 'F')))
                        return elastori__jfail(j, "invalid \\u escape (need four hex digits)");
                }
                j->pos += 4; c = '?';
            } else if (!strchr("\"\\/bfnrt", c)) return elastori__jfail(j, "invalid escape in a string");
        }
        if (k + 1 < cap) buf[k++] = c;
    }
    if (j->pos >= j->len) return elastori__jfail(j, "unterminated string");
    j->pos++;
    if (cap) buf[k] = 0;
    return 1;
}

static int elastori__jnumber(elastori__json *j, double *out) {
    size_t start, k;
    char buf[72], *end;
    elastori__ws(j);
    start = j->pos;
    if (j->pos < j->len && j->s[j->pos] == '-') j->pos++;
    if (j->pos >= j->len || j->s[j->pos] < '0' || j->s[j->pos] > '9') return elastori__jfail(j, "expected a number");
    while (j->pos < j->len && j->s[j->pos] >= '0' && j->s[j->pos] <= '9') j->pos++;
    if (j->pos < j->len && j->s[j->pos] == '.') {
        j->pos++;
        if (j->pos >= j->len || j->s[j->pos] < '0' || j->s[j->pos] > '9') return elastori__jfail(j, "malformed number");
        while (j->pos < j->len && j->s[j->pos] >= '0' && j->s[j->pos] <= '9') j->pos++;
    }
    if (j->pos < j->len && (j->s[j->pos] == 'e' || j->s[j->pos] == 'E')) {
        j->pos++;
        if (j->pos < j->len && (j->s[j->pos] == '+' || j->s[j->pos] == '-')) j->pos++;
        if (j->pos >= j->len || j->s[j->pos] < '0' || j->s[j->pos] > '9') return elastori__jfail(j, "malformed number");
        while (j->pos < j->len && j->s[j->pos] >= '0' && j->s[j->pos] <= '9') j->pos++;
    }
    if (j->pos - start >= sizeof buf) return elastori__jfail(j, "number too long");
    for (k = 0; k < j->pos - start; ++k) buf[k] = j->s[start + k];
    buf[k] = 0;
    {
        /* strtod reads the locale's decimal point; JSON's is '.' */
        const char *dp = localeconv()->decimal_point;
        if (dp && dp[0] && dp[0] != '.') for (k = 0; buf[k]; ++k) if (buf[k] == '.') buf[k] = dp[0];
    }
    *out = strtod(buf, &end);
    if (!(*out == *out) || *out - *out != 0) return elastori__jfail(j, "number out of range");
    return 1;
}

static int elastori__jliteral(elastori__json *j, const char *word) {
    size_t n = strlen(word);
    elastori__ws(j);
    if (j->pos + n > j->len || memcmp(j->s + j->pos, word, n) != 0) return 0;
    j->pos += n;
    return 1;
}

static int elastori__jskip(elastori__json *j) {
    int c = elastori__peek(j);
    if (++j->depth > 64) return elastori__jfail(j, "nesting deeper than 64");
    if (c == '{' || c == '[') {
        char close = c == '{' ? '}' : ']';
        j->pos++;
        if (elastori__peek(j) == (unsigned char)close) { j->pos++; j->depth--; return 1; }
        for (;;) {
            if (c == '{') {
                char key[2];
                if (!elastori__jstring(j, key, sizeof key) || !elastori__expect(j, ':')) return 0;
            }
            if (!elastori__jskip(j)) return 0;
            if (elastori__peek(j) == ',') { j->pos++; continue; }
            if (!elastori__expect(j, close)) return 0;
            break;
        }
    } else if (c == '"') {
        char tmp[2];
        if (!elastori__jstring(j, tmp, sizeof tmp)) return 0;
    } else if (c == 't' || c == 'f' || c == 'n') {
        if (!elastori__jliteral(j, "true") && !elastori__jliteral(j, "false") && !elastori__jliteral(j, "null"))
            return elastori__jfail(j, "unknown literal");
    } else {
        double d;
        if (!elastori__jnumber(j, &d)) return 0;
    }
    j->depth--;
    return 1;
}

/* Iterates an array: returns 1 before each element (consuming '[' or ','), 0 after the
   closing bracket or on error (then j->failed is set). *state starts at 0. */
static int elastori__jnext(elastori__json *j, int *state) {
    if (*state == 0) {
        if (!elastori__expect(j, '[')) return 0;
        *state = 1;
        if (elastori__peek(j) == ']') { j->pos++; return 0; }
        return 1;
    }
    if (elastori__peek(j) == ',') { j->pos++; return 1; }
    if (elastori__peek(j) == ']') { j->pos++; return 0; }
    elastori__jfail(j, "expected ',' or ']'");
    return 0;
}

static void elastori__set_path(elastori__json *j, const char *key, long i, long k) {
    if (k >= 0) snprintf(j->path, sizeof j->path, "%s[%ld][%ld]", key, i, k);
    else if (i >= 0) snprintf(j->path, sizeof j->path, "%s[%ld]", key, i);
    else snprintf(j->path, sizeof j->path, "%s", key);
}

/* [[n, n(, n)], ...] of reals (min..max per row, stored padded to max); nulls allowed when
   set_vec is given (the row is then marked unset). */
static int elastori__read_rows(elastori__json *j, const char *key, elastori__vec *out, elastori__vec *rowlen, int minc, int maxc,
                               elastori__vec *set_vec, int integers) {
    int st = 0;
    long i = 0;
    out->elem = sizeof(double);
    if (rowlen) rowlen->elem = sizeof(int);
    if (set_vec) set_vec->elem = 1;
    while (elastori__jnext(j, &st)) {
        int st2 = 0, k = 0;
        double pad = 0;
        elastori__set_path(j, key, i, -1);
        if (set_vec && elastori__jliteral(j, "null")) {
            unsigned char no = 0;
            for (k = 0; k < maxc; ++k) if (!elastori__vec_push(j, out, &pad)) return 0;
            if (!elastori__vec_push(j, set_vec, &no)) return 0;
            ++i;
            continue;
        }
        while (elastori__jnext(j, &st2)) {
            double d;
            elastori__set_path(j, key, i, k);
            if (k >= maxc) return elastori__jfail(j, "too many entries");
            if (!elastori__jnumber(j, &d)) return 0;
            if (integers && (d < 0 || d > 2e9 || d != (double)(long)d)) return elastori__jfail(j, "expected a non-negative integer index");
            if (!elastori__vec_push(j, out, &d)) return 0;
            ++k;
        }
        if (j->failed) return 0;
        elastori__set_path(j, key, i, -1);
        if (k < minc) return elastori__jfail(j, "too few entries");
        if (rowlen && !elastori__vec_push(j, rowlen, &k)) return 0;
        for (; k < maxc && !rowlen; ++k) if (!elastori__vec_push(j, out, &pad)) return 0;
        if (set_vec) { unsigned char yes = 1; if (!elastori__vec_push(j, set_vec, &yes)) return 0; }
        ++i;
    }
    return !j->failed;
}

/* [n | null, ...] of reals */
static int elastori__read_numbers(elastori__json *j, const char *key, elastori__vec *out, elastori__vec *set_vec) {
    int st = 0;
    long i = 0;
    out->elem = sizeof(double); set_vec->elem = 1;
    while (elastori__jnext(j, &st)) {
        double d = 0;
        unsigned char set = 1;
        elastori__set_path(j, key, i, -1);
        if (elastori__jliteral(j, "null")) set = 0;
        else if (!elastori__jnumber(j, &d)) return 0;
        if (!elastori__vec_push(j, out, &d) || !elastori__vec_push(j, set_vec, &set)) return 0;
        ++i;
    }
    return !j->failed;
}

static int elastori__read_strings1(elastori__json *j, const char *key, elastori__vec *out) {
    int st = 0;
    long i = 0;
    out->elem = 8;
    while (elastori__jnext(j, &st)) {
        char b[8];
        elastori__set_path(j, key, i, -1);
        if (!elastori__jstring(j, b, sizeof b)) return 0;
        if (!elastori__vec_push(j, out, b)) return 0;
        ++i;
    }
    return !j->failed;
}

static int elastori__read_bools(elastori__json *j, const char *key, elastori__vec *out) {
    int st = 0;
    long i = 0;
    out->elem = 1;
    while (elastori__jnext(j, &st)) {
        unsigned char b;
        elastori__set_path(j, key, i, -1);
        if (elastori__jliteral(j, "true")) b = 1;
        else if (elastori__jliteral(j, "false") || elastori__jliteral(j, "null")) b = 0;
        else return elastori__jfail(j, "expected true or false");
        if (!elastori__vec_push(j, out, &b)) return 0;
        ++i;
    }
    return !j->failed;
}

/* Reads one frame object; with nframes, also walks file_frames and reads frame `want` (>= 1)
   into chosen. */
/* The keys the reader keeps; one of them twice in a frame is refused (JSON leaves duplicates
   undefined, and which one wins would be a guess). */
static int elastori__known_key(const char *key) {
    static const char *const known[] = {"vertices_coords", "edges_vertices", "faces_vertices", "edges_assignment", "edges_foldAngle",
                                        "vertices_elastori:support", "vertices_elastori:anchor", "edges_elastori:stiffness",
                                        "edges_elastori:restAngle", "edges_elastori:kind", "frame_unit", "frame_inherit", "frame_parent",
                                        "file_frames", "edges_foldAngles"};
    int i;
    for (i = 0; i < (int)(sizeof known / sizeof known[0]); ++i) if (!strcmp(key, known[i])) return i == 14 ? 4 : i;
    return -1;
}

static int elastori__read_frame(elastori__json *j, elastori__frame *f, int want, elastori__frame *chosen, int *nframes) {
    unsigned seen = 0;
    if (!elastori__expect(j, '{')) return 0;
    if (elastori__peek(j) == '}') { j->pos++; return 1; }
    for (;;) {
        char key[64];
        int kk;
        j->path[0] = 0;
        if (!elastori__jstring(j, key, sizeof key) || !elastori__expect(j, ':')) return 0;
        elastori__set_path(j, key, -1, -1);
        if ((kk = elastori__known_key(key)) >= 0) {
            if (seen & (1u << kk)) return elastori__jfail(j, "duplicate key");
            seen |= 1u << kk;
        }
        if (!strcmp(key, "vertices_coords")) { if (!elastori__read_rows(j, key, &f->coords, &f->coords_dim, 2, 3, NULL, 0)) return 0; }
        else if (!strcmp(key, "edges_vertices")) { if (!elastori__read_rows(j, key, &f->edges, NULL, 2, 2, NULL, 1)) return 0; }
        else if (!strcmp(key, "faces_vertices")) { if (!elastori__read_rows(j, key, &f->fverts, &f->fsize, 3, 1 << 20, NULL, 1)) return 0; }
        else if (!strcmp(key, "edges_assignment")) { if (!elastori__read_strings1(j, key, &f->assign)) return 0; }
        else if (!strcmp(key, "edges_foldAngle") || !strcmp(key, "edges_foldAngles")) {
            elastori__vec_free(j->al, &f->angle); elastori__vec_free(j->al, &f->angle_set);
            if (!elastori__read_numbers(j, key, &f->angle, &f->angle_set)) return 0;
        } else if (!strcmp(key, "vertices_elastori:support")) { if (!elastori__read_bools(j, key, &f->support)) return 0;
        } else if (!strcmp(key, "vertices_elastori:anchor")) {
            if (!elastori__read_rows(j, key, &f->anchor, NULL, 3, 3, &f->anchor_set, 0)) return 0;
        } else if (!strcmp(key, "edges_elastori:stiffness")) {
            if (!elastori__read_numbers(j, key, &f->stiff, &f->stiff_set)) return 0;
        } else if (!strcmp(key, "edges_elastori:restAngle")) {
            if (!elastori__read_numbers(j, key, &f->rest, &f->rest_set)) return 0;
        } else if (!strcmp(key, "edges_elastori:kind")) {
            if (!elastori__read_strings1(j, key, &f->kinds)) return 0;
        } else if (!strcmp(key, "frame_unit")) {
            if (!elastori__jstring(j, f->unit, sizeof f->unit)) return 0;
        } else if (!strcmp(key, "frame_inherit")) {
            f->has_inherit = 1;
            if (elastori__jliteral(j, "true")) f->inherit = 1;
            else if (!elastori__jliteral(j, "false")) return elastori__jfail(j, "expected true or false");
        } else if (!strcmp(key, "frame_parent")) {
            double d;
            if (!elastori__jnumber(j, &d)) return 0;
            f->parent = d >= 0 && d < 1e9 ? (int)d : -1;
        } else if (!strcmp(key, "file_frames") && nframes) {
            int st = 0, k = 0;
            while (elastori__jnext(j, &st)) {
                ++k;
                elastori__set_path(j, "file_frames", k - 1, -1);
                if (k == want) { if (!elastori__read_frame(j, chosen, 0, NULL, NULL)) return 0; }
                else if (!elastori__jskip(j)) return 0;
            }
            if (j->failed) return 0;
            *nframes = k;
        } else if (!elastori__jskip(j))
            return 0;
        if (elastori__peek(j) == ',') { j->pos++; continue; }
        if (!elastori__expect(j, '}')) return 0;
        return 1;
    }
}

static void elastori__frame_free(const elastori_allocator *al, elastori__frame *f) {
    elastori__vec *v[16];
    int i;
    v[0] = &f->coords; v[1] = &f->coords_dim; v[2] = &f->edges; v[3] = &f->assign; v[4] = &f->angle; v[5] = &f->angle_set;
    v[6] = &f->fsize; v[7] = &f->fverts; v[8] = &f->support; v[9] = &f->anchor; v[10] = &f->anchor_set; v[11] = &f->stiff;
    v[12] = &f->stiff_set; v[13] = &f->rest; v[14] = &f->rest_set; v[15] = &f->kinds;
    for (i = 0; i < 16; ++i) elastori__vec_free(al, v[i]);
}

/* Faces of a planar crease pattern without faces_vertices: trace the faces of the edge graph
   drawn in the plane of its two widest coordinates (each half-edge u->v continues with the
   edge leaving v just clockwise of v->u); the traced cycles with negative area are the outer
   boundaries and are dropped. */
static int elastori__rebuild_faces(elastori__json *j, const double *X, int nv, const int *ev, int ne, elastori__vec *fsize,
                                   elastori__vec *fverts) {
    const elastori_allocator *al = j->al;
    int *start = NULL, *out = NULL, *used = NULL, *cyc = NULL, a0 = 0, a1 = 1, i, k, h, ok = 1;
    double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300}, *ang = NULL;
    size_t H = 2 * (size_t)ne;
    for (i = 0; i < nv; ++i)
        for (k = 0; k < 3; ++k) { if (X[3 * i + k] < lo[k]) lo[k] = X[3 * i + k]; if (X[3 * i + k] > hi[k]) hi[k] = X[3 * i + k]; }
    {
        /* the two widest axes, in a right-handed order so that counter-clockwise stays so */
        int drop = 0;
        for (k = 1; k < 3; ++k) if (hi[k] - lo[k] < hi[drop] - lo[drop]) drop = k;
        a0 = (drop + 1) % 3; a1 = (drop + 2) % 3;
    }
    start = (int *)al->alloc(((size_t)nv + 1) * sizeof(int), al->user);
    out = (int *)al->alloc((H + 1) * sizeof(int), al->user);
    used = (int *)al->alloc((H + 1) * sizeof(int), al->user);
    cyc = (int *)al->alloc((H + 1) * sizeof(int), al->user);
    ang = (double *)al->alloc((H + 1) * sizeof(double), al->user);
    if (!start || !out || !used || !cyc || !ang) {
        ok = 0;
        j->failed = ELASTORI_ERROR_OUT_OF_MEMORY;
        elastori__fail(j->err, ELASTORI_ERROR_OUT_OF_MEMORY, "fold: out of memory rebuilding faces");
        goto done;
    }
    /* half-edges out of each vertex (half-edge 2e: u->v, 2e+1: v->u), sorted by angle */
    for (i = 0; i <= nv; ++i) start[i] = 0;
    for (i = 0; i < ne; ++i) { start[ev[2 * i] + 1]++; start[ev[2 * i + 1] + 1]++; }
    for (i = 0; i < nv; ++i) start[i + 1] += start[i];
    {
        int *fill = (int *)al->alloc(((size_t)nv + 1) * sizeof(int), al->user);
        if (!fill) {
            ok = 0;
            j->failed = ELASTORI_ERROR_OUT_OF_MEMORY;
            elastori__fail(j->err, ELASTORI_ERROR_OUT_OF_MEMORY, "fold: out of memory rebuilding faces");
            goto done;
        }
        for (i = 0; i < nv; ++i) fill[i] = start[i];
        for (i = 0; i < ne; ++i) { out[fill[ev[2 * i]]++] = 2 * i; out[fill[ev[2 * i + 1]]++] = 2 * i + 1; }
        al->free(fill, ((size_t)nv + 1) * sizeof(int), al->user);
    }
    for (h = 0; h < (int)H; ++h) {
        int u = (h & 1) ? ev[2 * (h / 2) + 1] : ev[2 * (h / 2)];
        int v = (h & 1) ? ev[2 * (h / 2)] : ev[2 * (h / 2) + 1];
        ang[h] = atan2(X[3 * v + a1] - X[3 * u + a1], X[3 * v + a0] - X[3 * u + a0]);
    }
    for (i = 0; i < nv; ++i) /* insertion sort: degrees are small */
        for (k = start[i] + 1; k < start[i + 1]; ++k) {
            int t = out[k], q = k;
            while (q > start[i] && ang[out[q - 1]] > ang[t]) { out[q] = out[q - 1]; --q; }
            out[q] = t;
        }
    for (h = 0; h < (int)H; ++h) used[h] = 0;
    for (h = 0; h < (int)H; ++h) {
        int c = 0, cur = h, guard = 0;
        double area = 0;
        if (used[h]) continue;
        while (!used[cur] && guard++ <= (int)H) {
            int v = (cur & 1) ? ev[2 * (cur / 2)] : ev[2 * (cur / 2) + 1], twin = cur ^ 1, p, nxt = -1;
            used[cur] = 1;
            cyc[c++] = (cur & 1) ? ev[2 * (cur / 2) + 1] : ev[2 * (cur / 2)];
            for (p = start[v]; p < start[v + 1]; ++p) if (out[p] == twin) break;
            /* the edge just clockwise of v->u: the previous one in counter-clockwise order */
            nxt = out[p > start[v] ? p - 1 : start[v + 1] - 1];
            cur = nxt;
        }
        for (k = 0; k < c; ++k) {
            const double *pa = X + 3 * cyc[k], *pb = X + 3 * cyc[(k + 1) % c];
            area += pa[a0] * pb[a1] - pb[a0] * pa[a1];
        }
        if (area > 0 && c >= 3) {
            double dd;
            if (!elastori__vec_push(j, fsize, &c)) { ok = 0; goto done; }
            for (k = 0; k < c; ++k) { dd = cyc[k]; if (!elastori__vec_push(j, fverts, &dd)) { ok = 0; goto done; } }
        }
    }
done:
    if (start) al->free(start, ((size_t)nv + 1) * sizeof(int), al->user);
    if (out) al->free(out, (H + 1) * sizeof(int), al->user);
    if (used) al->free(used, (H + 1) * sizeof(int), al->user);
    if (cyc) al->free(cyc, (H + 1) * sizeof(int), al->user);
    if (ang) al->free(ang, (H + 1) * sizeof(double), al->user);
    return ok;
}

/* The fields a FOLD frame is read from: the chosen frame's own, or the top level's where the
   frame inherits and does not set the field (frame 0 is the top level). */
typedef struct elastori__picked {
    const elastori__vec *coords, *coords_dim, *edges, *assign, *angle, *angle_set, *fsize, *fverts, *support, *anchor, *anchor_set,
        *stiff, *stiff_set, *rest, *rest_set, *kinds;
} elastori__picked;

static elastori__picked elastori__pick_fields(const elastori__frame *top, const elastori__frame *c, int chosen_ok, int inherit) {
    elastori__picked pk;
#define ELASTORI__PICK(field) pk.field = chosen_ok && (c->field.elem || !inherit) ? &c->field : &top->field
    ELASTORI__PICK(coords); ELASTORI__PICK(coords_dim); ELASTORI__PICK(edges); ELASTORI__PICK(assign); ELASTORI__PICK(angle);
    ELASTORI__PICK(angle_set); ELASTORI__PICK(fsize); ELASTORI__PICK(fverts); ELASTORI__PICK(support); ELASTORI__PICK(anchor);
    ELASTORI__PICK(anchor_set); ELASTORI__PICK(stiff); ELASTORI__PICK(stiff_set); ELASTORI__PICK(rest); ELASTORI__PICK(rest_set);
    ELASTORI__PICK(kinds);
#undef ELASTORI__PICK
    return pk;
}

/* The edges' fields of a FOLD frame: the assignment's kind (elastori's own kinds win), angle,
   stiffness and rest angle, each checked. */
static elastori_result elastori__fold_edges(elastori_fold *fold, int ne, const elastori__picked *pk, elastori_error *err) {
    const elastori__vec *vas = pk->assign, *vkd = pk->kinds, *van = pk->angle, *vans = pk->angle_set, *vst = pk->stiff;
    const elastori__vec *vsts = pk->stiff_set, *vre = pk->rest, *vres = pk->rest_set;
    elastori_result res;
    int i;
    for (i = 0; i < ne; ++i) {
        char a = vas->n ? ((char *)vas->p)[8 * (size_t)i] : 'U';
        elastori_edge_kind kd;
        if (a >= 'a' && a <= 'z') a = (char)(a - 'a' + 'A');
        switch (a) {
        case 'B': kd = ELASTORI_EDGE_DEFAULT; break;     /* the mesh knows its boundary */
        case 'M': case 'V': case 'U': kd = ELASTORI_EDGE_CREASE; break;
        case 'F': case 'J': kd = ELASTORI_EDGE_BENDING; break; /* a join is inside one flat face */
        case 'C': kd = ELASTORI_EDGE_BOUNDARY; break;    /* a cut: refused by the model if inside */
        default:
            res = elastori__fail(err, ELASTORI_ERROR_INVALID_MESH, "fold: edges_assignment[%d] = \"%c\" is not one of B M V F U C J", i,
                                 a ? a : '?');
            return res;
        }
        if (vkd->n) { /* elastori's own kinds win: they keep rigid hinges rigid */
            const char *kn = (const char *)vkd->p + 8 * (size_t)i;
            if (!strncmp(kn, "rigid", 5)) kd = ELASTORI_EDGE_RIGID;
            else if (!strncmp(kn, "bending", 7)) kd = ELASTORI_EDGE_BENDING;
            else if (!strncmp(kn, "crease", 6)) kd = ELASTORI_EDGE_CREASE;
        }
        fold->edge_assignment[i] = a;
        fold->edge_kind[i] = kd;
        fold->edge_has_angle[i] = van->n ? ((unsigned char *)vans->p)[i] : 0;
        fold->edge_fold_angle[i] = fold->edge_has_angle[i] ? (elastori_real)((double *)van->p)[i] : 0;
        fold->edge_has_stiffness[i] = vst->n ? ((unsigned char *)vsts->p)[i] : 0;
        fold->edge_stiffness[i] = fold->edge_has_stiffness[i] ? (elastori_real)((double *)vst->p)[i] : 0;
        if (fold->edge_has_stiffness[i] && !(fold->edge_stiffness[i] >= 0)) {
            res = elastori__fail(err, ELASTORI_ERROR_INVALID_MESH, "fold: edges_elastori:stiffness[%d] is negative", i);
            return res;
        }
        fold->edge_has_rest[i] = vre->n ? ((unsigned char *)vres->p)[i] : 0;
        fold->edge_rest_angle[i] = fold->edge_has_rest[i] ? (elastori_real)((double *)vre->p)[i]
                                                          : (elastori_real)NAN; /* NaN: the angle in the file's coordinates */
        if (fold->edge_has_angle[i] && ELASTORI_FABS(fold->edge_fold_angle[i]) > 180) {
            res = elastori__fail(err, ELASTORI_ERROR_INVALID_MESH, "fold: edges_foldAngle[%d] = %g is outside [-180, 180]", i,
                                 (double)fold->edge_fold_angle[i]);
            return res;
        }
        if (fold->edge_has_rest[i] && ELASTORI_FABS(fold->edge_rest_angle[i]) > 360) {
            res = elastori__fail(err, ELASTORI_ERROR_INVALID_MESH, "fold: edges_elastori:restAngle[%d] is outside [-360, 360]", i);
            return res;
        }
    }
    return ELASTORI_OK;
}

/* edges_vertices: no edge from a vertex to itself, every index in range. */
static elastori_result elastori__fold_check_edges(const elastori__vec *ve, int nv, int ne, elastori_error *err) {
    const double *ev = (const double *)ve->p;
    int i;
    for (i = 0; i < 2 * ne; ++i) {
        if ((i & 1) && ev[i] == ev[i - 1])
            return elastori__fail(err, ELASTORI_ERROR_INVALID_MESH, "fold: edges_vertices[%d] joins vertex %.0f to itself", i / 2, ev[i]);
        if (ev[i] >= nv)
            return elastori__fail(err, ELASTORI_ERROR_INVALID_MESH, "fold: edges_vertices[%d][%d] = %.0f is out of range (%d vertices)",
                                  i / 2, i % 2, ev[i], nv);
    }
    return ELASTORI_OK;
}

/* Every per-edge and per-vertex array present has one entry an edge or a vertex. */
static elastori_result elastori__fold_check_counts(const elastori__picked *pk, int nv, int ne, elastori_error *err) {
    const struct { const elastori__vec *v; int per; const char *name; } arrays[7] = {
        {pk->assign, ne, "edges_assignment"},          {pk->angle_set, ne, "edges_foldAngle"},
        {pk->stiff_set, ne, "edges_elastori:stiffness"}, {pk->rest_set, ne, "edges_elastori:restAngle"},
        {pk->support, nv, "vertices_elastori:support"}, {pk->anchor_set, nv, "vertices_elastori:anchor"},
        {pk->kinds, ne, "edges_elastori:kind"}};
    int i;
    for (i = 0; i < 7; ++i)
        if (arrays[i].v->elem && arrays[i].v->n != (size_t)arrays[i].per)
            return elastori__fail(err, ELASTORI_ERROR_INVALID_MESH, "fold: %s has %lu entries, expected %d", arrays[i].name,
                                  (unsigned long)arrays[i].v->n, arrays[i].per);
    return ELASTORI_OK;
}

/* faces_vertices missing: the faces rebuilt from the planar graph of the edges (X: the
   coordinates padded to 3D), into rebuilt_size / rebuilt_verts, which pk then points at. */
static elastori_result elastori__fold_rebuild(elastori__json *j, const double *X, int nv, int ne, elastori__picked *pk,
                                              elastori__vec *rebuilt_size, elastori__vec *rebuilt_verts, elastori_error *err) {
    const elastori_allocator *al = j->al;
    int *ev = (int *)al->alloc((size_t)(2 * ne + 1) * sizeof(int), al->user), i, ok;
    if (!ev) return elastori__fail(err, ELASTORI_ERROR_OUT_OF_MEMORY, "fold: out of memory");
    for (i = 0; i < 2 * ne; ++i) ev[i] = (int)((const double *)pk->edges->p)[i];
    ok = ne && elastori__rebuild_faces(j, X, nv, ev, ne, rebuilt_size, rebuilt_verts) && rebuilt_size->n;
    al->free(ev, (size_t)(2 * ne + 1) * sizeof(int), al->user);
    if (!ok)
        return j->failed ? j->failed
                         : elastori__fail(err, ELASTORI_ERROR_INVALID_MESH,
                                          "fold: faces_vertices is missing and no face could be rebuilt from edges_vertices");
    pk->fsize = rebuilt_size; pk->fverts = rebuilt_verts;
    return ELASTORI_OK;
}

/* faces_vertices: every index in range (named by face and corner). */
static elastori_result elastori__fold_check_faces(const elastori__picked *pk, int nv, elastori_error *err) {
    const double *fv = (const double *)pk->fverts->p;
    const int *fs = (const int *)pk->fsize->p;
    int nf = (int)pk->fsize->n, ni = (int)pk->fverts->n, i;
    for (i = 0; i < ni; ++i)
        if (fv[i] >= nv) {
            int f = 0;
            long acc = 0;
            while (f < nf && acc + fs[f] <= i) acc += fs[f++];
            return elastori__fail(err, ELASTORI_ERROR_INVALID_MESH, "fold: faces_vertices[%d][%ld] = %.0f is out of range (%d vertices)", f,
                                  (long)i - acc, fv[i], nv);
        }
    return ELASTORI_OK;
}

/* One block for every output array of the fold, carved in place. */
static elastori_result elastori__fold_carve(elastori_fold *fold, const elastori_allocator *al, int nv, int ne, int nf, int ni,
                                            elastori_error *err) {
    size_t off = 0, bytes = (size_t)nv * 3 * sizeof(elastori_real) * 2 +
                            (size_t)ne * (2 * sizeof(int) + 3 * sizeof(elastori_real) + 4 + sizeof(elastori_edge_kind)) +
                            (size_t)nf * sizeof(int) + (size_t)ni * sizeof(int) + (size_t)nv * 2 + 64;
    fold->block = al->alloc(bytes, al->user);
    if (!fold->block) return elastori__fail(err, ELASTORI_ERROR_OUT_OF_MEMORY, "fold: out of memory");
    fold->block_bytes = bytes; fold->alloc = *al;
#define ELASTORI__CARVE(ptr, type, count)                                                                                                  \
    do {                                                                                                                                   \
        off = (off + 7u) & ~(size_t)7u;                                                                                                    \
        ptr = (type *)((char *)fold->block + off);                                                                                         \
        off += (size_t)(count) * sizeof(type);                                                                                             \
    } while (0)
    ELASTORI__CARVE(fold->coords, elastori_real, 3 * nv);
    ELASTORI__CARVE(fold->vertex_anchor, elastori_real, 3 * nv);
    ELASTORI__CARVE(fold->edge_vertices, int, 2 * ne);
    ELASTORI__CARVE(fold->edge_fold_angle, elastori_real, ne);
    ELASTORI__CARVE(fold->edge_stiffness, elastori_real, ne);
    ELASTORI__CARVE(fold->edge_rest_angle, elastori_real, ne);
    ELASTORI__CARVE(fold->edge_kind, elastori_edge_kind, ne);
    ELASTORI__CARVE(fold->edge_assignment, char, ne);
    ELASTORI__CARVE(fold->edge_has_angle, unsigned char, ne);
    ELASTORI__CARVE(fold->edge_has_stiffness, unsigned char, ne);
    ELASTORI__CARVE(fold->edge_has_rest, unsigned char, ne);
    ELASTORI__CARVE(fold->face_sizes, int, nf);
    ELASTORI__CARVE(fold->face_vertices, int, ni);
    ELASTORI__CARVE(fold->vertex_support, unsigned char, nv);
    ELASTORI__CARVE(fold->vertex_has_anchor, unsigned char, nv);
#undef ELASTORI__CARVE
    ELASTORI_ASSERT(off <= bytes);
    return ELASTORI_OK;
}

/* The fold's arrays from the picked fields, checked; the coordinates padded to 3D. */
static elastori_result elastori__fold_arrays(elastori__json *j, elastori__picked *pk, int frame, elastori_fold *fold,
                                             elastori__vec *rebuilt_size, elastori__vec *rebuilt_verts, elastori_error *err) {
    const elastori_allocator *al = j->al;
    const double *src = (const double *)pk->coords->p;
    int nv = (int)pk->coords_dim->n, ne = (int)(pk->edges->n / 2), i, k;
    size_t q = 0, xbytes = (size_t)nv * 3 * sizeof(double);
    elastori_result res;
    double *X;
    if (!nv) return elastori__fail(err, ELASTORI_ERROR_INVALID_MESH, "fold: vertices_coords is missing or empty (frame %d)", frame);
    if (!(X = (double *)al->alloc(xbytes, al->user))) return elastori__fail(err, ELASTORI_ERROR_OUT_OF_MEMORY, "fold: out of memory");
    for (i = 0; i < nv; ++i) {
        int d = ((const int *)pk->coords_dim->p)[i];
        X[3 * i] = src[q]; X[3 * i + 1] = src[q + 1]; X[3 * i + 2] = d == 3 ? src[q + 2] : 0;
        q += (size_t)d;
    }
    res = elastori__fold_check_edges(pk->edges, nv, ne, err);
    if (res == ELASTORI_OK) res = elastori__fold_check_counts(pk, nv, ne, err);
    if (res == ELASTORI_OK && !pk->fsize->n) {
        res = elastori__fold_rebuild(j, X, nv, ne, pk, rebuilt_size, rebuilt_verts, err);
        fold->faces_rebuilt = res == ELASTORI_OK;
    }
    if (res == ELASTORI_OK) res = elastori__fold_check_faces(pk, nv, err);
    if (res == ELASTORI_OK) res = elastori__fold_carve(fold, al, nv, ne, (int)pk->fsize->n, (int)pk->fverts->n, err);
    if (res == ELASTORI_OK) for (i = 0; i < 3 * nv; ++i) fold->coords[i] = (elastori_real)X[i];
    al->free(X, xbytes, al->user);
    if (res != ELASTORI_OK) return res;
    fold->vertex_count = nv; fold->edge_count = ne; fold->face_count = (int)pk->fsize->n; fold->index_count = (int)pk->fverts->n;
    for (i = 0; i < 2 * ne; ++i) fold->edge_vertices[i] = (int)((const double *)pk->edges->p)[i];
    res = elastori__fold_edges(fold, ne, pk, err);
    if (res != ELASTORI_OK) {
        al->free(fold->block, fold->block_bytes, al->user);
        return res;
    }
    for (i = 0; i < fold->face_count; ++i) fold->face_sizes[i] = ((const int *)pk->fsize->p)[i];
    for (i = 0; i < fold->index_count; ++i) fold->face_vertices[i] = (int)((const double *)pk->fverts->p)[i];
    for (i = 0; i < nv; ++i) {
        fold->vertex_support[i] = pk->support->n ? ((const unsigned char *)pk->support->p)[i] : 0;
        fold->vertex_has_anchor[i] = pk->anchor->n ? ((const unsigned char *)pk->anchor_set->p)[i] : 0;
        for (k = 0; k < 3; ++k)
            fold->vertex_anchor[3 * i + k] = fold->vertex_has_anchor[i] ? (elastori_real)((const double *)pk->anchor->p)[3 * i + k] : 0;
    }
    return ELASTORI_OK;
}

ELASTORI_DEF elastori_result elastori_fold_read(const char *text, size_t len, int frame, const elastori_allocator *alloc,
                                                elastori_fold *fold, elastori_error *err) {
    elastori__json j;
    elastori__frame top, chosen;
    elastori__picked pk;
    elastori_allocator al;
    int nframes = 0, chosen_ok = 0, inherit = 0;
    elastori__vec rebuilt_size, rebuilt_verts;
    elastori_result res = ELASTORI_OK;
    if (!fold) return elastori__fail(err, ELASTORI_ERROR_INVALID_ARGUMENT, "fold_read: fold is NULL");
    memset(fold, 0, sizeof *fold);
    if (!text) return elastori__fail(err, ELASTORI_ERROR_INVALID_ARGUMENT, "fold_read: text is NULL");
    if (frame < 0) return elastori__fail(err, ELASTORI_ERROR_INVALID_ARGUMENT, "fold_read: frame %d is negative", frame);
    if (alloc) al = *alloc;
    else { al.alloc = elastori__default_alloc; al.free = elastori__default_free; al.user = NULL; }
    memset(&j, 0, sizeof j);
    memset(&top, 0, sizeof top); memset(&chosen, 0, sizeof chosen);
    memset(&rebuilt_size, 0, sizeof rebuilt_size); memset(&rebuilt_verts, 0, sizeof rebuilt_verts);
    rebuilt_size.elem = sizeof(int); rebuilt_verts.elem = sizeof(double);
    j.s = text; j.len = len; j.al = &al; j.err = err;
    if (len >= 3 && (unsigned char)text[0] == 0xEF && (unsigned char)text[1] == 0xBB && (unsigned char)text[2] == 0xBF)
        j.pos = 3; /* a UTF-8 byte-order mark */
    if (!elastori__read_frame(&j, &top, frame, &chosen, &nframes)) res = j.failed ? j.failed : ELASTORI_ERROR_INVALID_MESH;
    else if (elastori__peek(&j) != -1) {
        j.path[0] = 0;
        elastori__jfail(&j, "text after the top-level object");
        res = ELASTORI_ERROR_INVALID_MESH;
    } else if (frame > nframes)
        res = elastori__fail(err, ELASTORI_ERROR_INVALID_ARGUMENT, "fold: frame %d requested, the file has frames 0..%d", frame, nframes);
    if (res == ELASTORI_OK) {
        if (frame >= 1) { chosen_ok = 1; inherit = chosen.has_inherit && chosen.inherit; }
        pk = elastori__pick_fields(&top, &chosen, chosen_ok, inherit);
        res = elastori__fold_arrays(&j, &pk, frame, fold, &rebuilt_size, &rebuilt_verts, err);
    }
    if (res == ELASTORI_OK) {
        fold->frame_count = nframes + 1;
        memcpy(fold->unit, (chosen_ok && chosen.unit[0]) ? chosen.unit : top.unit, sizeof fold->unit);
    } else
        memset(fold, 0, sizeof *fold);
    elastori__frame_free(&al, &top); elastori__frame_free(&al, &chosen);
    elastori__vec_free(&al, &rebuilt_size); elastori__vec_free(&al, &rebuilt_verts);
    return res;
}

ELASTORI_DEF void elastori_fold_free(elastori_fold *fold) {
    if (fold && fold->block) fold->alloc.free(fold->block, fold->block_bytes, fold->alloc.user);
    if (fold) memset(fold, 0, sizeof *fold);
}

ELASTORI_DEF elastori_result elastori_fold_desc(elastori_fold *fold, elastori_real crease_stiffness, elastori_real bending_stiffness,
                                                elastori_model_desc *desc) {
    int e;
    if (!fold || !desc || !fold->block || !(crease_stiffness >= 0) || !(bending_stiffness >= 0)) return ELASTORI_ERROR_INVALID_ARGUMENT;
    for (e = 0; e < fold->edge_count; ++e)
        if (!fold->edge_has_stiffness[e])
            fold->edge_stiffness[e] = fold->edge_kind[e] == ELASTORI_EDGE_CREASE ? crease_stiffness
                                      : (fold->edge_kind[e] == ELASTORI_EDGE_BENDING || fold->edge_kind[e] == ELASTORI_EDGE_RIGID)
                                          ? bending_stiffness
                                          : 0;
    {
        elastori_model_desc kept = *desc; /* the caller's choices that the file does not make */
        memset(desc, 0, sizeof *desc);
        desc->solver = kept.solver;
        desc->max_anchors = kept.max_anchors;
        desc->flat_start = kept.flat_start;
        desc->worker_count = kept.worker_count;
        desc->enqueue_task = kept.enqueue_task;
        desc->finish_task = kept.finish_task;
        desc->user_task_context = kept.user_task_context;
    }
    desc->vertex_count = fold->vertex_count; desc->dim = 3; desc->coords = fold->coords;
    desc->face_count = fold->face_count; desc->face_sizes = fold->face_sizes; desc->face_vertices = fold->face_vertices;
    desc->edge_count = fold->edge_count; desc->edge_vertices = fold->edge_vertices; desc->edge_kinds = fold->edge_kind;
    desc->edge_rest_angle = fold->edge_rest_angle;
    desc->edge_stiffness = fold->edge_stiffness;
    desc->crease_stiffness = crease_stiffness;
    desc->bending_stiffness = bending_stiffness > 0 ? bending_stiffness : 1;
    return ELASTORI_OK;
}

ELASTORI_DEF elastori_result elastori_fold_targets(const elastori_model *m, const elastori_fold *fold, elastori_real *target_deg,
                                                   unsigned char *has_target) {
    int e;
    if (!m || !fold || !target_deg || !has_target) return ELASTORI_ERROR_INVALID_ARGUMENT;
    for (e = 0; e < m->ne; ++e) { target_deg[e] = 0; has_target[e] = 0; }
    for (e = 0; e < fold->edge_count; ++e) {
        int me = elastori_find_edge(m, fold->edge_vertices[2 * e], fold->edge_vertices[2 * e + 1]);
        if (me >= 0 && fold->edge_has_angle[e]) { target_deg[me] = fold->edge_fold_angle[e]; has_target[me] = 1; }
    }
    return ELASTORI_OK;
}

ELASTORI_DEF elastori_result elastori_fold_apply(elastori_model *m, const elastori_fold *fold) {
    int v;
    elastori_result r;
    if (!m || !fold || fold->vertex_count != elastori_vertex_count(m)) return ELASTORI_ERROR_INVALID_ARGUMENT;
    for (v = 0; v < fold->vertex_count; ++v) {
        if (fold->vertex_support[v] && (r = elastori_set_support(m, v, 1)) != ELASTORI_OK) return r;
        if (fold->vertex_has_anchor[v] && (r = elastori_set_anchor(m, v, fold->vertex_anchor + 3 * v)) != ELASTORI_OK) return r;
    }
    return ELASTORI_OK;
}


ELASTORI_DEF elastori_result elastori_obj_write(const elastori_model *m, elastori_write_fn write, void *user) {
    elastori__out o;
    int v, t, e, k;
    if (!m || !write) return ELASTORI_ERROR_INVALID_ARGUMENT;
    memset(&o, 0, sizeof o);
    o.write = write; o.user = user;
    elastori__put(&o, "# elastori: %d vertices, %d triangles, creases as lines\n", m->nv, m->nt);
    for (v = 0; v < m->nv; ++v) {
        elastori__r p[3];
        for (k = 0; k < 3; ++k) p[k] = m->z[3 * v + k] * m->lbar + m->origin[k];
        elastori__put_real(&o, "v ", p[0]); elastori__put_real(&o, " ", p[1]); elastori__put_real(&o, " ", p[2]);
        elastori__put(&o, "\n");
    }
    for (t = 0; t < m->nt; ++t) elastori__put(&o, "f %d %d %d\n", m->tri[3 * t] + 1, m->tri[3 * t + 1] + 1, m->tri[3 * t + 2] + 1);
    for (e = 0; e < m->ne; ++e)
        if (m->edge_kind[e] == ELASTORI_EDGE_CREASE) elastori__put(&o, "l %d %d\n", m->edge_v[2 * e] + 1, m->edge_v[2 * e + 1] + 1);
    elastori__flush(&o);
    return o.failed ? ELASTORI_ERROR_INVALID_ARGUMENT : ELASTORI_OK;
}
#endif /* ELASTORI_NO_FOLD */

#endif /* ELASTORI_IMPLEMENTATION_DONE */
#endif /* ELASTORI_IMPLEMENTATION */

/*
------------------------------------------------------------------------------
This software is available under 2 licenses -- choose whichever you prefer.
------------------------------------------------------------------------------
ALTERNATIVE A - MIT License
Copyright (c) 2026 the elastori authors
Permission is hereby granted, free of charge, to any person obtaining a copy of
this software and associated documentation files (the "Software"), to deal in
the Software without restriction, including without limitation the rights to
use, copy, modify, merge, publish, distribute, sublicense, and/or sell copies
of the Software, and to permit persons to whom the Software is furnished to do
so, subject to the following conditions:
The above copyright notice and this permission notice shall be included in all
copies or substantial portions of the Software.
THE SOFTWARE IS PROVIDED "AS IS", WITHOUT WARRANTY OF ANY KIND, EXPRESS OR
IMPLIED, INCLUDING BUT NOT LIMITED TO THE WARRANTIES OF MERCHANTABILITY,
FITNESS FOR A PARTICULAR PURPOSE AND NONINFRINGEMENT. IN NO EVENT SHALL THE
AUTHORS OR COPYRIGHT HOLDERS BE LIABLE FOR ANY CLAIM, DAMAGES OR OTHER
LIABILITY, WHETHER IN AN ACTION OF CONTRACT, TORT OR OTHERWISE, ARISING FROM,
OUT OF OR IN CONNECTION WITH THE SOFTWARE OR THE USE OR OTHER DEALINGS IN THE
SOFTWARE.
------------------------------------------------------------------------------
ALTERNATIVE B - Public Domain (www.unlicense.org)
This is free and unencumbered software released into the public domain.
Anyone is free to copy, modify, publish, use, compile, sell, or distribute this
software, either in source code form or as a compiled binary, for any purpose,
commercial or non-commercial, and by any means.
In jurisdictions that recognize copyright laws, the author or authors of this
software dedicate any and all copyright interest in the software to the public
domain. We make this dedication in retroactive to the benefit of the public at
large and to the detriment of our heirs and successors. We intend this
dedication to be an overt act of relinquishment in perpetuity of all present
and future rights to this software under copyright law.
------------------------------------------------------------------------------
*/
