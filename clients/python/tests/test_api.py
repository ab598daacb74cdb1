"""The module's API: building, streaming, reports, stubs and help text."""

import ast
import os
import pydoc

import numpy as np
import pytest

import roadmap_monitor as rm
from conftest import grow

STUBS = os.path.join(os.path.dirname(__file__), "..", "roadmap_monitor.pyi")


def test_the_readme_example_runs_and_converges():
    config = rm.MonitorConfig(2, witness_count=100, seed=1, criterion="confident", node_cap=5000)
    monitor = rm.Monitor(config, "boxes-2d")
    scene = rm.Scene("boxes-2d")
    ids, qs, edges = grow(scene, 600, seed=9, radius=0.15)
    reports = []
    for start in range(0, 600, 100):
        monitor.add_nodes(ids[start:start + 100], qs[start:start + 100])
        block = edges[(edges[:, 1] >= start) & (edges[:, 1] < start + 100)]
        monitor.add_edges(block)
        reports.append(monitor.checkpoint())
        if monitor.should_stop():
            break
    last = reports[-1]
    assert [r.checkpoint for r in reports] == list(range(1, len(reports) + 1))
    assert last.nodes == monitor.nodes == len(monitor) == min(600, 100 * len(reports))
    assert last.witnesses == 100 and monitor.witnesses.shape == (100, 2)
    assert last.coverage > 0.9
    assert monitor.converged() == last.converged
    assert monitor.should_stop() == (last.stopped_by is not None)
    assert monitor.last_report == last


def test_report_fields_are_the_core_json_names_with_the_intervals():
    monitor = rm.Monitor(rm.MonitorConfig(2, [[0.2, 0.2], [0.8, 0.8]]), "boxes-2d")
    monitor.add_node(1, [0.1, 0.1])
    monitor.add_node(2, np.array([0.2, 0.1]))
    assert monitor.add_edge(1, 2) is True
    assert monitor.add_edge(2, 1) is False
    report = monitor.checkpoint()
    d = report.to_dict()
    for name, value in d.items():
        assert getattr(report, name) == value
    assert report.figures.to_dict() == {k: d[k] for k in report.figures.to_dict()}
    assert report.coverage_interval == (d["coverage_low"], d["coverage_high"])
    assert report.connectivity_interval == (d["connectivity_low"], d["connectivity_high"])
    assert (report.nodes, report.edges, report.components, report.revealing) == (2, 1, 1, 2)
    assert isinstance(report.coverage, float) and isinstance(report.nodes, int)
    assert set(d) <= set(dir(report))
    with pytest.raises(AttributeError, match="no field"):
        report.no_such_figure
    figures = monitor.figures()
    assert figures.to_dict() == report.figures.to_dict()


def _stub_fields(class_name):
    tree = ast.parse(open(STUBS).read())
    for node in tree.body:
        if isinstance(node, ast.ClassDef) and node.name == class_name:
            return {n.target.id for n in node.body if isinstance(n, ast.AnnAssign)}
    raise AssertionError("no class %s in the stubs" % class_name)


def test_the_stubs_declare_every_field_the_core_reports():
    monitor = rm.Monitor(rm.MonitorConfig(1, [[0.5]]), rm.Scene.from_json('{"type": "boxes", "lower": [0], "upper": [1]}'))
    monitor.add_node(0, [0.25])
    report = monitor.checkpoint()
    assert set(report.to_dict()) == _stub_fields("Report")
    assert set(report.figures.to_dict()) == _stub_fields("Figures")


def test_the_stubs_name_every_public_method():
    tree = ast.parse(open(STUBS).read())
    for node in tree.body:
        if isinstance(node, ast.ClassDef) and hasattr(rm, node.name) and not issubclass(getattr(rm, node.name), Exception):
            declared = {n.name for n in node.body if isinstance(n, ast.FunctionDef)}
            actual = {n for n in dir(getattr(rm, node.name)) if not n.startswith("_")}
            assert actual <= declared | _stub_fields(node.name), (node.name, actual - declared)


def test_help_reads_well():
    text = pydoc.render_doc(rm.Monitor, renderer=pydoc.plaintext)
    for phrase in ["visible(p, q) -> bool", "rollback", "all or none", "add_nodes", "checkpoint",
                   "without the GIL", "snapshot"]:
        assert phrase in text, phrase
    assert "dimension" in pydoc.render_doc(rm.MonitorConfig, renderer=pydoc.plaintext)
    for cls in [rm.Monitor, rm.MonitorConfig, rm.Scene, rm.Report, rm.Figures]:
        assert cls.__doc__ and cls.__module__ == "roadmap_monitor"
    for name in ["add_node", "add_nodes", "add_edges", "remove_edge", "remove_node", "checkpoint",
                 "figures", "converged", "should_stop", "snapshot", "restore"]:
        assert getattr(rm.Monitor, name).__doc__, name


def test_config_reads_back_what_it_was_given():
    config = rm.MonitorConfig(3, np.zeros((4, 3)), usable_fraction=0.2, usable_basis="total",
                              criterion="spec3b:window=4", confidence=0.9)
    assert (config.dimension, config.usable_fraction, config.usable_basis, config.confidence) == (3, 0.2, "total", 0.9)
    assert config.witnesses.shape == (4, 3) and config.witness_count is None
    assert config.criterion == "spec3b"
    capped = rm.MonitorConfig(2, criterion="none", node_cap=10)
    assert "node_cap" in capped.criterion


def test_node_cap_stops_and_names_itself(boxes):
    monitor = rm.Monitor(rm.MonitorConfig(2, witness_count=20, seed=3, criterion="none", node_cap=50), boxes)
    ids, qs, edges = grow(boxes, 60, seed=4, radius=0.2)
    monitor.add_nodes(ids[:40], qs[:40])
    assert monitor.checkpoint().stopped_by is None and not monitor.should_stop()
    monitor.add_nodes(ids[40:], qs[40:])
    report = monitor.checkpoint()
    assert report.stopped_by == "node_cap" and monitor.should_stop() and not monitor.converged()


def test_removals_keep_the_figures_exact():
    monitor = rm.Monitor(rm.MonitorConfig(2, [[0.1, 0.2]]), "boxes-2d")
    monitor.add_nodes([0, 1, 2, 3], [[0.1, 0.2], [0.15, 0.2], [0.2, 0.3], [0.25, 0.35]])
    assert monitor.add_edges([(0, 1), (1, 2), (2, 3)]) == 3
    assert monitor.checkpoint().components == 1
    monitor.remove_edge(2, 1)
    assert (monitor.checkpoint().components, monitor.edges) == (2, 2)
    monitor.remove_node(3)
    assert (monitor.nodes, monitor.edges, monitor.contains_node(3)) == (3, 1, False)
    assert monitor.configuration(3) is None
    monitor.add_node(3, [0.25, 0.35])  # back, with its configuration
    assert list(monitor.configuration(3)) == [0.25, 0.35]


def test_robot_scenes_by_name():
    hook = rm.Scene("hook-2d")
    monitor = rm.Monitor(rm.MonitorConfig(hook.dimension, witness_count=30, seed=2), hook)
    ids, qs, edges = grow(hook, 80, seed=5, radius=0.3)
    monitor.add_nodes(ids, qs)
    monitor.add_edges(edges)
    report = monitor.checkpoint()
    assert report.nodes == 80 and report.edges == len(edges) and report.oracle_calls > 0
    assert "hook" in rm.Scene.builtin_names() and "boxes-2d" in rm.Scene.builtin_names()
