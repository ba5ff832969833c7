/* examples/thread_pool.h: a small pthread pool to plug into elastori_model_desc's
   enqueue_task / finish_task (the CLI's --threads, the bench's two-worker rows, the tests).

       tp_pool pool;
       tp_pool_start(&pool, 2);                      (the calling thread is worker 0)
       desc.worker_count = pool.workers;
       desc.enqueue_task = tp_enqueue; desc.finish_task = tp_finish; desc.user_task_context = &pool;
       ... create the model, step it ...
       tp_pool_stop(&pool);                          (after the model is destroyed)

   enqueue hands the items to the pool's threads one at a time and returns at once; finish lets
   the calling thread take items too and returns when every item has run. One task at a time,
   which is how elastori uses it. A game's job system plugs in the same way.
   An idle thread spins for a while (TP_SPIN checks, about half a millisecond on the bench
   machine) before it sleeps, and so does finish: a frame hands over tasks every few hundred
   microseconds, and waking a sleeping thread takes tens of them (with 2e4 checks, 5 us, the
   workers fell asleep between a frame's tasks: bench/HISTORY-2026-12-22.md). (GCC / Clang
   atomics.) */
#ifndef ELASTORI_THREAD_POOL_H
#define ELASTORI_THREAD_POOL_H

#include <pthread.h>
#include <stdlib.h>

#ifndef TP_SPIN
#define TP_SPIN 2000000
#endif

typedef struct tp_pool {
    int workers; /* threads, the caller included */
    pthread_t *threads;
    pthread_mutex_t lock;
    pthread_cond_t work, done;
    elastori_task_fn *task;
    void *context;
    int items, next_item, pending, generation, quit;
} tp_pool;

typedef struct tp_worker {
    tp_pool *pool;
    int id;
} tp_worker;

/* Runs items of the current task until none is left; called with the lock held. */
static void tp_drain(tp_pool *p, int worker) {
    while (p->next_item < p->items) {
        int i = p->next_item++;
        pthread_mutex_unlock(&p->lock);
        p->task(i, i + 1, worker, p->context);
        pthread_mutex_lock(&p->lock);
        if (__atomic_sub_fetch(&p->pending, 1, __ATOMIC_ACQ_REL) == 0) pthread_cond_broadcast(&p->done);
    }
}

static void *tp_thread(void *arg) {
    tp_worker *w = (tp_worker *)arg;
    tp_pool *p = w->pool;
    int seen = 0;
    pthread_mutex_lock(&p->lock);
    for (;;) {
        int spin;
        pthread_mutex_unlock(&p->lock);
        for (spin = 0; spin < TP_SPIN && __atomic_load_n(&p->generation, __ATOMIC_ACQUIRE) == seen &&
                       !__atomic_load_n(&p->quit, __ATOMIC_ACQUIRE);
             ++spin) {
        }
        pthread_mutex_lock(&p->lock);
        while (!p->quit && p->generation == seen) pthread_cond_wait(&p->work, &p->lock);
        if (p->quit) break;
        seen = p->generation;
        tp_drain(p, w->id);
    }
    pthread_mutex_unlock(&p->lock);
    free(w);
    return NULL;
}

/* Returns 0 on success; workers < 2 starts no thread (everything on the caller). */
static int tp_pool_start(tp_pool *p, int workers) {
    int i;
    p->workers = workers < 1 ? 1 : workers;
    p->task = NULL; p->context = NULL;
    p->items = p->next_item = p->pending = p->generation = p->quit = 0;
    p->threads = NULL;
    if (pthread_mutex_init(&p->lock, NULL) || pthread_cond_init(&p->work, NULL) || pthread_cond_init(&p->done, NULL)) return -1;
    if (p->workers < 2) return 0;
    p->threads = (pthread_t *)malloc(sizeof(pthread_t) * (size_t)(p->workers - 1));
    if (!p->threads) return -1;
    for (i = 1; i < p->workers; ++i) {
        tp_worker *w = (tp_worker *)malloc(sizeof *w);
        if (!w) return -1;
        w->pool = p; w->id = i;
        if (pthread_create(&p->threads[i - 1], NULL, tp_thread, w)) { free(w); return -1; }
    }
    return 0;
}

static void tp_pool_stop(tp_pool *p) {
    int i;
    pthread_mutex_lock(&p->lock);
    __atomic_store_n(&p->quit, 1, __ATOMIC_RELEASE);
    pthread_cond_broadcast(&p->work);
    pthread_mutex_unlock(&p->lock);
    for (i = 1; i < p->workers && p->threads; ++i) pthread_join(p->threads[i - 1], NULL);
    free(p->threads);
    pthread_mutex_destroy(&p->lock);
    pthread_cond_destroy(&p->work);
    pthread_cond_destroy(&p->done);
}

static void *tp_enqueue(elastori_task_fn *task, int item_count, int min_range, void *task_context, void *user_context) {
    tp_pool *p = (tp_pool *)user_context;
    (void)min_range; /* items are handed out one at a time */
    pthread_mutex_lock(&p->lock);
    p->task = task; p->context = task_context;
    p->items = item_count; p->next_item = 0;
    __atomic_store_n(&p->pending, item_count, __ATOMIC_RELEASE);
    __atomic_store_n(&p->generation, p->generation + 1, __ATOMIC_RELEASE);
    pthread_cond_broadcast(&p->work);
    pthread_mutex_unlock(&p->lock);
    return p;
}

static void tp_finish(void *user_task, void *user_context) {
    tp_pool *p = (tp_pool *)user_task;
    (void)user_context;
    int spin;
    pthread_mutex_lock(&p->lock);
    tp_drain(p, 0);
    pthread_mutex_unlock(&p->lock);
    for (spin = 0; spin < TP_SPIN && __atomic_load_n(&p->pending, __ATOMIC_ACQUIRE) > 0; ++spin) {
    }
    pthread_mutex_lock(&p->lock);
    while (p->pending > 0) pthread_cond_wait(&p->done, &p->lock);
    pthread_mutex_unlock(&p->lock);
}

#endif
