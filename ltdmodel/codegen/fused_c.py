"""The fixed C of the fused program (:mod:`ltdmodel.codegen.fused`), apart from the Python
that writes a model's own C around it: the thread pool and the fill of ``W`` (:data:`POOL`),
the dispatch file's head (:data:`HEAD`), a kernel's loop (:data:`KERNEL`) and the data block
of the dispatch file's tables (:data:`DATA`).  ``LTDP_`` is replaced by the library's name.
:func:`ltdmodel.codegen.fused.source_version` hashes these texts into the library's key.
"""

POOL = r"""
/* a counter threads wait on: they spin, then block on its condition variable */
typedef struct {
  pthread_cond_t cond;
  atomic_int sleepers;
} LTDP_event;

/* the worker thread: one per library and process, started at the first two-thread call */
typedef struct {
  pthread_mutex_t mutex;
  pthread_mutex_t busy;          /* held by the caller that uses the worker */
  atomic_long go;                /* jobs posted */
  atomic_long released;          /* jobs the worker has let go of */
  atomic_intptr_t slot;          /* the job posted (0: none, 1: the worker has it) */
  LTDP_event on_go, on_released, on_done;
  pid_t pid;                     /* the process the worker runs in (0: none) */
} LTDP_pool_t;
static LTDP_pool_t LTDP_pool;
static atomic_long LTDP_pool_pid;
static int LTDP_threads = 1;
static long LTDP_spin_ns = 50000;

void LTDP_set_threads(int n, int spin_us) {
  LTDP_threads = n >= 2 ? 2 : 1;
  LTDP_spin_ns = spin_us < 0 ? 0 : 1000L * spin_us;
}

static long LTDP_now_ns(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec * 1000000000L + ts.tv_nsec;
}

static void LTDP_relax(void) {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#endif
}

/* wait until *v >= target: spin, then block on ev */
static void LTDP_wait(atomic_long* v, long target, LTDP_event* ev) {
  long t0 = 0;
  int k = 0;
  while (atomic_load(v) < target) {
    LTDP_relax();
    if (++k % 64) continue;
    /* the other thread may wait for this core (a loaded machine): let it run */
    sched_yield();
    if (!t0) t0 = LTDP_now_ns();
    else if (LTDP_now_ns() - t0 > LTDP_spin_ns) break;
  }
  if (atomic_load(v) >= target) return;
  pthread_mutex_lock(&LTDP_pool.mutex);
  atomic_fetch_add(&ev->sleepers, 1);
  while (atomic_load(v) < target) pthread_cond_wait(&ev->cond, &LTDP_pool.mutex);
  atomic_fetch_sub(&ev->sleepers, 1);
  pthread_mutex_unlock(&LTDP_pool.mutex);
}

/* *v += 1, and wake whoever blocks on ev (sequentially consistent: a waiter that found *v
   low has counted itself a sleeper before this reads the sleepers) */
static void LTDP_post(atomic_long* v, LTDP_event* ev) {
  atomic_fetch_add(v, 1);
  if (atomic_load(&ev->sleepers)) {
    pthread_mutex_lock(&LTDP_pool.mutex);
    pthread_cond_broadcast(&ev->cond);
    pthread_mutex_unlock(&LTDP_pool.mutex);
  }
}

static void LTDP_task(LTDP_job* job, int tid, const int* t);

/* the job's phases in order; within one, the tasks go to whichever thread claims them
   first, and a phase ends when all its tasks are done (by either thread) */
static void LTDP_run(LTDP_job* job, int tid) {
  int ph, lo, n, k;
  for (ph = 0; ph < job->n_phases; ++ph) {
    lo = ph ? job->ends[ph - 1] : 0;
    n = job->ends[ph] - lo;
    while ((k = (int)atomic_fetch_add(&job->next[ph], 1)) < n) {
      LTDP_task(job, tid, job->tasks + 4 * (lo + k));
      LTDP_post(&job->done[ph], &LTDP_pool.on_done);
    }
    LTDP_wait(&job->done[ph], n, &LTDP_pool.on_done);
  }
}

static void* LTDP_worker(void* unused) {
  long seen = 0;
  intptr_t j;
  (void)unused;
  for (;;) {
    LTDP_wait(&LTDP_pool.go, seen + 1, &LTDP_pool.on_go);
    seen = atomic_load(&LTDP_pool.go);
    j = atomic_load(&LTDP_pool.slot);
    if (j > 1 && atomic_compare_exchange_strong(&LTDP_pool.slot, &j, 1)) {
      LTDP_run((LTDP_job*)j, 1);
      atomic_store(&LTDP_pool.slot, 0);
      LTDP_post(&LTDP_pool.released, &LTDP_pool.on_released);
    }
  }
  return 0;
}

/* a fresh pool in this process, once: after a fork the parent's worker does not exist
   here and its locks may be in any state (LTDP_pool_pid: the process whose pool is
   initialised, minus it while a thread initialises it) */
static void LTDP_pool_init(void) {
  long me = (long)getpid(), cur = atomic_load(&LTDP_pool_pid);
  if (cur == me) return;
  if (cur != -me && atomic_compare_exchange_strong(&LTDP_pool_pid, &cur, -me)) {
    memset(&LTDP_pool, 0, sizeof(LTDP_pool));
    pthread_mutex_init(&LTDP_pool.mutex, 0);
    pthread_cond_init(&LTDP_pool.on_go.cond, 0);
    pthread_cond_init(&LTDP_pool.on_released.cond, 0);
    pthread_cond_init(&LTDP_pool.on_done.cond, 0);
    pthread_mutex_init(&LTDP_pool.busy, 0);
    atomic_store(&LTDP_pool_pid, me);
    return;
  }
  while (atomic_load(&LTDP_pool_pid) != me) LTDP_relax();  /* another thread initialises */
}

/* start the worker if this process has none; 0 if it cannot run */
static int LTDP_start(void) {
  pthread_t th;
  pthread_attr_t attr;
  sigset_t all, old;
  Dl_info info;
  int ok;
  if (LTDP_pool.pid == getpid()) return 1;
  /* the library must stay loaded while its thread lives */
  if (dladdr((void*)&LTDP_start, &info) && info.dli_fname)
    dlopen(info.dli_fname, RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE);
  pthread_attr_init(&attr);
  pthread_attr_setdetachstate(&attr, PTHREAD_CREATE_DETACHED);
  sigfillset(&all);
  pthread_sigmask(SIG_SETMASK, &all, &old);  /* signals stay with the process's threads */
  ok = pthread_create(&th, &attr, LTDP_worker, 0) == 0;
  pthread_sigmask(SIG_SETMASK, &old, 0);
  pthread_attr_destroy(&attr);
  if (ok) LTDP_pool.pid = getpid();
  return ok;
}

/* run a job on this thread, with the worker's help if there is one: the caller returns
   only when the worker has let go of the job (or never took it) */
static void LTDP_dispatch(LTDP_job* job) {
  intptr_t mine = (intptr_t)job;
  long released;
  if (LTDP_threads < 2) { LTDP_run(job, 0); return; }
  LTDP_pool_init();
  if (pthread_mutex_trylock(&LTDP_pool.busy) != 0) { LTDP_run(job, 0); return; }
  if (!LTDP_start()) { pthread_mutex_unlock(&LTDP_pool.busy); LTDP_run(job, 0); return; }
  released = atomic_load(&LTDP_pool.released);
  atomic_store(&LTDP_pool.slot, mine);
  LTDP_post(&LTDP_pool.go, &LTDP_pool.on_go);
  LTDP_run(job, 0);
  if (!atomic_compare_exchange_strong(&LTDP_pool.slot, &mine, 0))
    LTDP_wait(&LTDP_pool.released, released + 1, &LTDP_pool.on_released);
  pthread_mutex_unlock(&LTDP_pool.busy);
}

/* group g's lanes c0 to c1, a block of BLOCK lanes at a time: its inputs gathered from W
   into the thread's buffer (transposed, one row of BLOCK lanes an input: small enough to
   stay in the first-level cache), the kernel, its outputs (and Jacobian values) stored */
static void LTDP_group(const LTDP_group_t* g, casadi_real* W, casadi_real* A,
                       casadi_real* buf, casadi_int c0, casadi_int c1) {
  casadi_real* out = buf + g->n_in * LTDP_BLOCK;
  casadi_int b, k, c, r, cnt, ce;
  const int* Gb;
  for (b = c0; b < c1; b += LTDP_BLOCK) {  /* c0: a multiple of BLOCK */
    cnt = c1 - b < LTDP_BLOCK ? c1 - b : LTDP_BLOCK;
    Gb = g->gather + (b / LTDP_BLOCK) * g->n_in * LTDP_BLOCK;  /* the block's table */
    if (g->direct) {
      g->direct(W, Gb, out, cnt);
    } else {
      for (k = 0; k < g->n_in; ++k) {
        const int* G = Gb + k * LTDP_BLOCK;
        casadi_real* d = buf + k * LTDP_BLOCK;
        for (c = 0; c < cnt; ++c) d[c] = W[G[c]];
      }
      g->kernel(buf, out, cnt);
    }
    ce = g->n - b < cnt ? g->n - b : cnt;
    for (c = 0; c < ce; ++c) {
      casadi_real* o = W + g->base + (b + c) * g->n_out;
      for (r = 0; r < g->n_out; ++r) o[r] = out[r * LTDP_BLOCK + c];
    }
    for (c = 0; c < ce && g->n_val; ++c) {
      casadi_real* a = A + g->a_offset + (b + c) * g->n_val;
      for (r = 0; r < g->n_val; ++r) a[r] = out[(g->n_out + r) * LTDP_BLOCK + c];
    }
  }
}

static void LTDP_task(LTDP_job* job, int tid, const int* t) {
  casadi_int i, j;
  switch (t[0]) {
    case 0: LTDP_group(job->groups + t[1], job->W, job->A, job->buf[tid], t[2], t[3]); break;
    case 2:
      for (i = t[2]; i < t[3]; ++i) {
        casadi_real acc = 0;
        for (j = LTDP_ptr[i]; j < LTDP_ptr[i + 1]; ++j)
          acc += job->A[LTDP_ia[j]] * job->B[LTDP_ib[j]];
        job->B[LTDP_n0 + i] = acc;
      }
      break;
    case 3:
      if (job->res[t[1]])
        for (i = t[2]; i < t[3]; ++i)
          job->res[t[1]][i] = job->B[LTDP_take[t[1]][i]] * LTDP_scale[t[1]][i];
      break;
  }
}

/* W = [x * nom; z; p; t; constants] */
static void LTDP_fill(const casadi_real** arg, casadi_real* W) {
  casadi_int i;
  for (i = 0; i < LTDP_nx; ++i) W[i] = arg[1] ? arg[1][i] * LTDP_nom[i] : 0;
  for (i = 0; i < LTDP_nz; ++i) W[LTDP_nx + i] = arg[2] ? arg[2][i] : 0;
  for (i = 0; i < LTDP_np; ++i) W[LTDP_nx + LTDP_nz + i] = arg[3] ? arg[3][i] : 0;
  W[LTDP_nx + LTDP_nz + LTDP_np] = arg[0] ? arg[0][0] : 0;
  for (i = 0; i < LTDP_nconst; ++i) W[LTDP_nx + LTDP_nz + LTDP_np + 1 + i] = LTDP_constants[i];
  for (i = 0; i < LTDP_ncgroup; ++i) W[LTDP_cpos[i]] = LTDP_cval[i];
}
"""

HEAD = r"""#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <stdatomic.h>
#include <string.h>
#include <time.h>
#include <unistd.h>
#ifndef casadi_real
#define casadi_real double
#endif
#ifndef casadi_int
#define casadi_int long long int
#endif
typedef void (*LTDP_kernel_t)(const casadi_real* restrict, casadi_real* restrict,
                              casadi_int);
typedef void (*LTDP_direct_t)(const casadi_real* restrict, const int* restrict,
                              casadi_real* restrict, casadi_int);
typedef struct {
  LTDP_kernel_t kernel;          /* reads the block buffer, or (direct) W */
  LTDP_direct_t direct;
  casadi_int n, lanes, n_in, n_out, n_val, base, a_offset;
  const int* gather;
} LTDP_group_t;
#define LTDP_MAX_PHASES 64
#define LTDP_BLOCK {block}
typedef struct {
  const LTDP_group_t* groups;
  const int* tasks;              /* rows kind, a, b, c; phase k ends at row ends[k] */
  const int* ends;
  int n_phases;
  casadi_real *W, *buf[2], *A, *B;   /* buf: each thread's block buffer */
  casadi_real** res;
  atomic_long next[LTDP_MAX_PHASES], done[LTDP_MAX_PHASES];  /* claimed, finished */
} LTDP_job;
"""

#: hidden: a kernel binds to its own library's copy (two libraries of one process may have
#: the same kernel under the same name)
HIDDEN = '__attribute__((visibility("hidden")))'
KERNEL = HIDDEN + """
void {name}({inputs}, casadi_real* restrict y, casadi_int n) {{
  /* n lanes (a multiple of LANES) of a block, counted so that gcc sees a multiple of the
     vector width: no scalar remainder, whose maths would round differently */
  casadi_int m = (n / {lanes}) * {lanes}, c;
  #pragma omp simd
  for (c = 0; c < m; ++c) {{
    {decl}
      {stmts}
  }}
}}
"""
#: a kernel written on vectors (ltdmodel.codegen.vector_kernels): four lanes a statement
VECTOR_KERNEL = HIDDEN + """
void {name}({inputs}, casadi_real* restrict y, casadi_int n) {{
  /* n lanes (a multiple of LANES), eight at a time: lanes past n read the table's padding
     (copies of the group's last instance) and are not stored */
  casadi_int c;
  for (c = 0; c < n; c += 8) {{
    {decl}
    {stmts}
  }}
}}
"""
#: a kernel's inputs: a block buffer (gathered before), or W through the index array
BUFFERED = "const casadi_real* restrict x"
DIRECT = "const casadi_real* restrict W, const int* restrict G"

#: the data block in the dispatch file's object (read from LTDP_data.bin beside it)
DATA = r"""
__asm__(".section .rodata\n.balign 64\n.globl LTDP_data\n.hidden LTDP_data\n"
        ".type LTDP_data, @object\nLTDP_data:\n.incbin \"LTDP_data.bin\"\n.previous\n");
extern const unsigned char LTDP_data[] __attribute__((visibility("hidden")));
"""
