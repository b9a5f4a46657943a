"""The three ament_python packages are real ROS 2 packages: package.xml format 3 naming every exec_depend their Python
imports need, setup.cfg installing executables into lib/<pkg> (where `ros2 run` looks), resource marker, share files,
the colcon install carrying each package's own config/ into share/<pkg>/config, and the repository's config/ made
only of links to those files (one source per file)."""
from __future__ import annotations

import ast
import configparser
import os
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

import rosproc

REPO = rosproc.REPO
PACKAGES = rosproc.PACKAGES

# import name -> acceptable package.xml keys (rosdep keys / ROS package names)
PY_DEPS = {
    "numpy": {"python3-numpy"},
    "yaml": {"python3-yaml"},
    "matplotlib": {"python3-matplotlib"},
    "mpl_toolkits": {"python3-matplotlib"},
    "scipy": {"python3-scipy"},
    "can": {"python3-can"},
    "can_remote": {"python3-can-remote-pip"},
    "canopen": {"canopen-pip"},
    "ruckig": {"python3-ruckig-pip"},
    "rosbags": {"python3-rosbags-pip"},
    "mcap": {"python3-mcap-pip"},
    "mcap_ros2": {"python3-mcap-ros2-support", "python3-mcap-ros2-support-pip"},
    "tqdm": {"python3-tqdm"},
    "websockets": {"python3-websockets"},
    "zstandard": {"python3-zstandard"},
    "lz4": {"python3-lz4"},
}
#: rosdep keys that exist in ros/rosdistro rosdep/{base,python}.yaml (checked 2026-12-15); every other python3-* /
#: *-pip key of a package.xml must be defined by the project's own rosdep source, rosdep/hexaglide.yaml
ROSDISTRO_KEYS = {"python3-numpy", "python3-yaml", "python3-matplotlib", "python3-can", "python3-tqdm",
                  "python3-pytest", "canopen-pip", "python3-rosbags-pip"}
#: ROS packages of an apt Jazzy install that the PyPI wheels do not provide (the launch files need them)
SYSTEM_ONLY = {"launch", "launch_ros"}
ROS_PY = {"rclpy", "ament_index_python", "rosidl_runtime_py", "rpyutils", "rcl_interfaces", "builtin_interfaces",
          "lifecycle_msgs", "rosgraph_msgs", "type_description_interfaces", "service_msgs", "unique_identifier_msgs",
          "action_msgs"}


def _is_ros_interface(mod: str) -> bool:
    return mod in ROS_PY or mod.endswith(("_msgs", "_srvs", "_interfaces"))


def _package_xml(pkg: str) -> ET.Element:
    return ET.parse(REPO / "src" / pkg / "package.xml").getroot()


def _depends(root: ET.Element, *tags: str) -> set[str]:
    return {(e.text or "").strip() for t in tags for e in root.findall(t)}


def _optional(node: ast.Try) -> bool:
    """A try whose handlers catch ImportError (or broader): the imports inside are optional."""
    for h in node.handlers:
        names = []
        if h.type is None:
            return True
        for t in (h.type.elts if isinstance(h.type, ast.Tuple) else [h.type]):
            names.append(getattr(t, "id", getattr(t, "attr", "")))
        if {"ImportError", "ModuleNotFoundError", "Exception", "BaseException"} & set(names):
            return True
    return False


def required_imports(pkg: str) -> dict[str, list[str]]:
    """Top-level modules imported (not optionally) by the package's own Python code -> where."""
    found: dict[str, list[str]] = {}
    for path in sorted((REPO / "src" / pkg / pkg).rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))

        def visit(node: ast.AST, optional: bool) -> None:
            for child in ast.iter_child_nodes(node):
                opt = optional
                if isinstance(child, ast.Try) and _optional(child):
                    for b in child.body:
                        visit_one(b, True)
                    for part in (child.handlers, child.orelse, child.finalbody):
                        for b in part:
                            visit_one(b, optional)
                    continue
                visit_one(child, opt)

        def visit_one(node: ast.AST, optional: bool) -> None:
            mods: list[str] = []
            if isinstance(node, ast.Import):
                mods = [a.name.split(".")[0] for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                mods = [node.module.split(".")[0]]
            if mods and not optional:
                for m in mods:
                    found.setdefault(m, []).append(f"{path.relative_to(REPO)}:{node.lineno}")
            visit(node, optional)

        visit(tree, False)
    return found


def _first_party_or_stdlib(mod: str, pkg: str) -> bool:
    return mod == pkg or mod in sys.stdlib_module_names or mod == "__future__"


@pytest.mark.parametrize("pkg", PACKAGES)
def test_package_xml_format3_and_exec_depends_cover_imports(pkg):
    root = _package_xml(pkg)
    assert root.tag == "package" and root.get("format") == "3"
    assert root.findtext("name") == pkg
    assert root.findtext("export/build_type") == "ament_python"
    for tag in ("version", "description", "maintainer", "license"):
        assert (root.findtext(tag) or "").strip(), f"package.xml of {pkg} has no <{tag}>"
    deps = _depends(root, "exec_depend", "depend")
    missing = []
    for mod, where in sorted(required_imports(pkg).items()):
        if _first_party_or_stdlib(mod, pkg):
            continue
        if mod in PACKAGES or _is_ros_interface(mod):
            need = {mod}
        elif mod in PY_DEPS:
            need = PY_DEPS[mod]
        else:
            missing.append(f"{mod} (imported at {where[0]}): unknown to this test; add it to PY_DEPS with its "
                           f"rosdep key and to src/{pkg}/package.xml")
            continue
        if not need & deps:
            missing.append(f"{mod} (imported at {where[0]}): add <exec_depend>{sorted(need)[0]}</exec_depend>")
    assert not missing, f"src/{pkg}/package.xml:\n  " + "\n  ".join(missing)


@pytest.mark.parametrize("pkg", PACKAGES)
def test_ros_exec_depends_exist_in_this_ros_install(pkg):
    """Every ROS (non-rosdep-python) exec_depend resolves in the ament index of the venv / install."""
    env = rosproc.install_env()
    prefixes = [p for p in env.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p] + [sys.prefix]
    unknown = []
    for dep in sorted(_depends(_package_xml(pkg), "exec_depend", "depend")):
        if dep.startswith("python3-") or dep.endswith("-pip") or dep in SYSTEM_ONLY:
            continue
        if not any((Path(p) / "share/ament_index/resource_index/packages" / dep).exists() for p in prefixes):
            unknown.append(dep)
    assert not unknown, f"{pkg}: exec_depends not found in any ament index: {unknown}"


@pytest.mark.parametrize("pkg", PACKAGES)
def test_setup_installs_executables_for_ros2_run(pkg):
    cfg = configparser.ConfigParser()
    cfg.read(REPO / "src" / pkg / "setup.cfg")
    assert cfg.get("install", "install_scripts") == f"$base/lib/{pkg}"
    assert cfg.get("develop", "script_dir") == f"$base/lib/{pkg}"
    assert (REPO / "src" / pkg / "resource" / pkg).is_file(), "ament resource marker missing"
    entries = rosproc.console_scripts(pkg)
    assert entries, f"src/{pkg}/setup.cfg declares no console_scripts"
    for exe, (module, func) in entries.items():
        # the colcon install holds every declared executable where `ros2 run <pkg> <exe>` looks
        path = rosproc.installed_executable(pkg, exe)
        assert f"'{exe}'" in path.read_text() and module.startswith(pkg + ".")


@pytest.mark.parametrize("pkg", PACKAGES)
def test_install_share_has_package_marker_and_config(pkg):
    share = rosproc.INSTALL / pkg / "share"
    assert (share / "ament_index/resource_index/packages" / pkg).is_file()
    assert (share / pkg / "package.xml").is_file()
    # the package's own config/ ships into share/<pkg>/config (same files, same content)
    src_cfg = REPO / "src" / pkg / "config"
    wanted = sorted(f.relative_to(src_cfg) for f in src_cfg.rglob("*") if f.is_file())
    assert wanted, f"src/{pkg}/config holds no file"
    for rel in wanted:
        inst = share / pkg / "config" / rel
        assert inst.is_file(), (f"{inst} missing: list its directory/extension in src/{pkg}/setup.cfg "
                                "[options.data_files] and rebuild (scripts/setup.sh)")
        src = src_cfg / rel
        # a source edited after the last build (live shared tree) is a stale install, not a packaging fault
        if src.stat().st_mtime <= inst.stat().st_mtime:
            assert inst.read_bytes() == src.read_bytes(), f"{inst} differs from {src}: rebuild"
    assert ".." not in (REPO / "src" / pkg / "setup.cfg").read_text(), "setup.cfg ships files from outside the package"


def test_repository_config_links_to_the_packages():
    """config/ at the top level is where people look and edit: every entry is a relative link to the one file a
    package ships, and every file a package ships has its link."""
    top = REPO / "config"
    linked = set()
    for f in top.rglob("*"):
        if f.is_dir():
            continue
        assert f.is_symlink(), f"{f}: a real file in config/ ships with no package; move it into src/<pkg>/config"
        target = os.readlink(f)
        assert not os.path.isabs(target), f"{f} -> {target}: use a relative link"
        real = f.resolve()
        assert real.is_file(), f"{f} -> {target}: dangling"
        rel = real.relative_to(REPO)
        assert rel.parts[0] == "src" and rel.parts[2] == "config", f"{f} -> {rel}: not a package's config"
        assert rel.relative_to(Path(*rel.parts[:3])) == f.relative_to(top), f"{f} -> {rel}: another name"
        linked.add(real)
    shipped = {f.resolve() for pkg in PACKAGES for f in (REPO / "src" / pkg / "config").rglob("*") if f.is_file()}
    assert shipped == linked, f"package config without a config/ link: {sorted(map(str, shipped - linked))}"


def test_installed_config_dirs_include_the_share_copy(tmp_path):
    """The installed hexaglide_kinematics.configio searches share/<pkg>/config (via AMENT_PREFIX_PATH)."""
    import subprocess

    env = rosproc.ros_env(domain_id=1)
    env["HEXAGLIDE_CONFIG_DIR"] = ""
    code = ("import os, sys; from pathlib import Path\n"
            "from hexaglide_kinematics import configio\n"
            "dirs = [str(d) for d in configio.config_dirs()]\n"
            "share = [d for d in dirs if '/share/hexaglide_kinematics/config' in d]\n"
            "print(share[0] if share else 'NONE')\n"
            "print(configio.find_config('hexaglide.yaml'))\n")
    out = subprocess.run([sys.executable, "-c", code], env=env, cwd=tmp_path, capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    share_dir, found = out.stdout.split()
    assert share_dir.endswith("install/hexaglide_kinematics/share/hexaglide_kinematics/config")
    assert Path(found).name == "hexaglide.yaml"


def test_sources_compile_on_python_3_12(tmp_path):
    """Ubuntu 24.04's system Jazzy runs Python 3.12: every project source must at least compile there."""
    import shutil
    import subprocess

    import glob

    cands = [shutil.which("python3.12"), "/usr/bin/python3.12",
             *sorted(glob.glob(os.path.expanduser("~/.pyenv/versions/3.12*/bin/python3.12")))]
    probe = "import sys; assert sys.version_info[:2] == (3, 12)"
    py312 = next((c for c in cands
                  if c and os.path.exists(c) and subprocess.run([c, "-c", probe], capture_output=True).returncode == 0),
                 None)
    if py312 is None:
        pytest.skip("no working python3.12 on this machine")
    out = subprocess.run([py312, "-W", "error::SyntaxWarning", "-m", "compileall", "-q", "-x", r"/(build|install|log)/",
                          "src", "tests", "bench", "scripts"],
                         cwd=REPO, env={**os.environ, "PYTHONPYCACHEPREFIX": str(tmp_path)},
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr


def test_rosdep_keys_resolve_from_rosdistro_or_the_shipped_source():
    """rosdep install --from-paths src --ignore-src resolves every key: rosdistro's, or rosdep/hexaglide.yaml's."""
    import yaml

    ours = yaml.safe_load((REPO / "rosdep" / "hexaglide.yaml").read_text())
    for key, rules in ours.items():
        assert {"ubuntu", "debian"} <= set(rules), f"rosdep/hexaglide.yaml: {key} needs ubuntu and debian rules"
    unresolved = []
    for pkg in PACKAGES:
        for dep in sorted(_depends(_package_xml(pkg), "exec_depend", "depend", "test_depend")):
            if (dep.startswith("python3-") or dep.endswith("-pip")) and dep not in ROSDISTRO_KEYS | set(ours):
                unresolved.append(f"{pkg}: {dep}")
    assert not unresolved, f"keys neither in rosdistro nor in rosdep/hexaglide.yaml: {unresolved}"
    readme = (REPO / "README.md").read_text()
    assert "rosdep install --from-paths src --ignore-src -y" in readme and "rosdep/hexaglide.yaml" in readme
