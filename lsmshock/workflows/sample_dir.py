"""Build a sample and write its directory: sample.h5, sample.json, sample.png, config.toml."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from lsmshock.config import Config, config_to_toml
from lsmshock.io.outdir import atomic_path, write_json, write_text
from lsmshock.io.provenance import versions
from lsmshock.io.sample_h5 import write_sample
from lsmshock.sample import Sample, build_sample


def write_sample_dir(
    cfg: Config, out: Path, plot: bool = True, progress: Callable[[str], None] | None = None
) -> tuple[Sample, list[str]]:
    """Build the sample of ``cfg`` into the existing directory ``out``.

    Files: ``config.toml`` (resolved config), ``sample.h5``, ``sample.json`` (summary
    figures, see ``Sample.summary``), ``sample.png`` (unless ``plot`` is false).
    Returns the sample and the notes of the build.
    """
    say = progress or (lambda _m: None)
    toml_text = config_to_toml(cfg)
    write_text(out / "config.toml", toml_text)
    sample, notes = build_sample(cfg, say)
    say("writing sample.h5")
    vers = versions()
    with atomic_path(out / "sample.h5") as tmp:
        write_sample(tmp, sample, toml_text, cfg.seed, vers)
    summary = sample.summary()
    summary.update(
        {"seed": cfg.seed, "target_porosity": cfg.voids.porosity, "notes": notes, "versions": vers}
    )
    write_json(out / "sample.json", summary)
    if plot:
        say("drawing sample.png")
        from lsmshock import plots

        fig = plots.sample_figure(sample)
        with atomic_path(out / "sample.png") as tmp:
            fig.savefig(tmp, dpi=150, format="png")
        plots.close(fig)
    return sample, notes
