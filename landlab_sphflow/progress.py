"""Progress of a whole-event run: a tqdm bar of simulated seconds."""
from contextlib import contextmanager


@contextmanager
def simulated_time_bar(enabled, total, sim):
    """Yield the callback :meth:`~landlab_sphflow.simulation.Simulation.run` reports the
    simulated seconds of each chunk to (``None`` unless ``enabled``); on a normal exit
    the bar is filled and says so if the mass came to rest; it is closed either way."""
    if not enabled:
        yield None
        return
    from tqdm.auto import tqdm

    bar = tqdm(total=total, unit="s", desc="SPHRunout", leave=False,
               bar_format="{l_bar}{bar}| {n:.1f}/{total:.0f} s simulated [{elapsed}]")
    try:
        yield bar.update
        if sim.at_rest:
            bar.set_postfix_str(f"at rest at {sim.time:.1f} s")
            bar.update(bar.total - bar.n)
    finally:
        bar.close()
