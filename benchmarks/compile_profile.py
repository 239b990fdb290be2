"""Compilation time per numba function, on a cold cache: where a first run's time goes.

Listens to numba's ``numba:compile`` events while the package is imported and the
side-by-side benchmark's tiny warm-up case runs, and prints the total and each function's
exclusive share (its own compile time, its callees' taken out), in process time (steadier
than wall time on a shared VM). Run it with an empty cache, e.g.

    NUMBA_CACHE_DIR=$(mktemp -d) python benchmarks/compile_profile.py
"""
import time

from numba.core import event


class CompileTimes(event.Listener):
    """Exclusive process time of each compiled function (callees' compiles taken out)."""

    def __init__(self):
        self.stack = []
        self.exclusive = {}

    def on_start(self, ev):
        self.stack.append((ev.data["dispatcher"].py_func.__qualname__, time.process_time()))

    def on_end(self, ev):
        name, start = self.stack.pop()
        spent = time.process_time() - start
        self.exclusive[name] = self.exclusive.get(name, 0.0) + spent
        if self.stack:
            parent = self.stack[-1][0]
            self.exclusive[parent] = self.exclusive.get(parent, 0.0) - spent


def main(top=25):
    listener = CompileTimes()
    event.register("numba:compile", listener)
    start = time.process_time()
    from parabola_vs_avaframe import warm_up  # imports the package
    warm_up()
    print(f"import + tiny case, cold cache: {time.process_time() - start:.1f} s process time")
    for name, spent in sorted(listener.exclusive.items(), key=lambda kv: -kv[1])[:top]:
        print(f"  {spent:6.2f} s  {name}")


if __name__ == "__main__":
    main()
