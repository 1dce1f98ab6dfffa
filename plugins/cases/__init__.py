"""sphkit's built-in validation and benchmark cases, installed as ``sphkit_plugins.cases`` and registered through
the ``sphkit`` entry-point group as a third party's cases would be (``registry.add_case``, ``registry.add_bench``).

Each case is the application of the methods to one published test: its scenes and variants, its metrics, its
charts, its command-line options and its cost before it runs. None of it is part of the core package."""

from sphkit.hookspecs import hookimpl


@hookimpl
def sphkit_register(registry):
    from . import bench_standard, cabin, dam_break, droplet, floating_box, sinking_box, spheric_t2

    registry.add_case(dam_break.DamBreak)
    registry.add_case(sinking_box.SinkingBox)
    registry.add_case(droplet.Droplet)
    registry.add_case(cabin.Cabin)
    registry.add_case(spheric_t2.SphericT2)
    registry.add_case(floating_box.FloatingBox)
    registry.add_bench(bench_standard.StandardScenes)
