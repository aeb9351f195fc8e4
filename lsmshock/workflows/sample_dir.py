"""Build a sample and write its directory (sample.h5, sample.json, sample.png, config.toml),
or check and copy a given one for a run (``run --sample``)."""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

from lsmshock.config import Config, config_from_text, config_to_toml
from lsmshock.io.outdir import atomic_path, write_json, write_text
from lsmshock.io.provenance import versions
from lsmshock.io.sample_h5 import read_sample, read_sample_config, write_sample
from lsmshock.sample import Sample, build_sample, sample_keys
from lsmshock.schema import ConfigError


def write_sample_dir(
    cfg: Config,
    out: Path,
    plot: bool = True,
    progress: Callable[[str], None] | None = None,
    sources: list[str] | None = None,
) -> tuple[Sample, list[str]]:
    """Build the sample of ``cfg`` into the existing directory ``out``.

    Files: ``config.toml`` (resolved config, headed by the ``sources`` that made it),
    ``sample.h5``, ``sample.json`` (summary
    figures, see ``Sample.summary``), ``sample.png`` (unless ``plot`` is false).
    Returns the sample and the notes of the build.
    """
    say = progress or (lambda _m: None)
    toml_text = config_to_toml(cfg)
    write_text(out / "config.toml", config_to_toml(cfg, sources))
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


def check_sample(path: Path, cfg: Config) -> Sample:
    """The sample at ``path`` (a sample.h5) if it is the one ``cfg`` builds; else a
    ConfigError naming each key of ``sample_keys`` on which the config the sample was
    built with and ``cfg`` differ, with both values. The bond thresholds are baked into
    the sample from its fracture energies, so a run may not say other ones."""
    if not path.is_file():
        raise ConfigError([("", f"no such file: {path}")], f"--sample {path}")
    try:
        stored = config_from_text(read_sample_config(path), f"{path} (its stored config)")
        sample = read_sample(path)
    except (OSError, ValueError) as exc:
        raise ConfigError([("", f"cannot read {path}: {exc}")], f"--sample {path}") from None
    built, wanted = sample_keys(stored), sample_keys(cfg)
    problems = [
        (k, f"the sample was built with {built[k]!r}, the config says {wanted[k]!r}")
        for k in wanted
        if built.get(k) != wanted[k]
    ]
    if problems:
        problems.append(
            (
                "",
                "a run uses the sample its config builds: drop --sample, or set these keys "
                "to the sample's values (its config is in the sample's directory, "
                "config.toml)",
            )
        )
        raise ConfigError(problems, f"--sample {path}")
    return sample


def copy_sample(path: Path, out: Path) -> None:
    """Copy a checked sample.h5 (and the sample.json beside it) into the run directory."""
    shutil.copyfile(path, out / "sample.h5")
    if (path.parent / "sample.json").is_file():
        shutil.copyfile(path.parent / "sample.json", out / "sample.json")
