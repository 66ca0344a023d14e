"""Check ROS 2 XML launch files (launch_xml + launch_ros) without a ROS install, and
show the command lines launch_ros would run.

PyPI has no ROS `launch` (the package of that name there is unrelated), so this checks
the files against the frontend vocabulary of launch/launch_ros as their Jazzy sources
define it: the tags and attributes each action's `parse()` reads, and the substitutions
`$(...)` exposed to the frontend. It also resolves `$(var)` (declared `<arg>`s, their
defaults or `name:=value` given on the command line) and `$(find-pkg-share PKG)` (the
package's source folder, where `install_to_share` folders come from) and reports, for
each `<node>`, the argv launch_ros builds: `EXE [args] --ros-args [ros_args]
-r __node:=NAME -r __ns:=NS --params-file FILE ...`, `<param name value>` written as
launch_ros writes them, a params file keyed by the node's full name.

argv: PKG_NAME PKG_DIR TMP_DIR LAUNCH_FILE [name:=value ...]. Prints one JSON object;
exits 1 with {"ok": false, "errors": [...]} if the file does not check."""

import json
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

COMMON = {"if", "unless"}
TAGS = {
    "launch": {"version"},
    "arg": {"name", "default", "description"},
    "let": {"name", "value"},
    "node": {"pkg", "exec", "name", "namespace", "output", "args", "ros_args", "respawn", "respawn_delay",
             "exec_name", "launch-prefix", "emulate_tty", "sigterm_timeout", "sigkill_timeout"},
    "param": {"name", "value", "from", "sep", "value-sep"},
    "remap": {"from", "to"},
    "env": {"name", "value"},
    "set_env": {"name", "value"},
    "executable": {"cmd", "cwd", "name", "output", "args", "shell", "launch-prefix", "emulate_tty",
                   "sigterm_timeout", "sigkill_timeout", "respawn", "respawn_delay"},
    "include": {"file"},
    "group": {"scoped", "forwarding"},
}
REQUIRED = {"arg": {"name"}, "let": {"name", "value"}, "node": {"exec"}, "remap": {"from", "to"},
            "executable": {"cmd"}, "include": {"file"}, "env": {"name", "value"}, "set_env": {"name", "value"}}
CHILDREN = {"launch": {"arg", "let", "node", "executable", "include", "group", "set_env"},
            "group": {"arg", "let", "node", "executable", "include", "group", "set_env"},
            "node": {"param", "remap", "env"}, "executable": {"env"}, "include": {"arg"}}
SUBSTITUTIONS = {"var", "env", "optenv", "find-pkg-share", "find-pkg-prefix", "find-exec", "exec-in-pkg",
                 "command", "eval", "dirname", "filename", "anon", "not", "and", "or", "equals", "notequals"}
SUB = re.compile(r"\$\(([a-z-]+)((?:\s+[^()\s]+)*)\s*\)")


def main() -> int:
    pkg, pkg_dir, tmp, path = sys.argv[1], Path(sys.argv[2]), Path(sys.argv[3]), Path(sys.argv[4])
    given = dict(a.split(":=", 1) for a in sys.argv[5:])
    errors: list[str] = []
    root = ET.parse(path).getroot()
    if root.tag != "launch":
        errors.append(f"root element is <{root.tag}>, not <launch>")
    values: dict[str, str] = {}

    def subst(text: str, where: str) -> str:
        def one(m: re.Match) -> str:
            name, args = m.group(1), m.group(2).split()
            if name not in SUBSTITUTIONS:
                errors.append(f"{where}: unknown substitution $({name})")
            elif name == "var":
                if not args or args[0] not in values:
                    errors.append(f"{where}: $(var {' '.join(args)}) is not a declared arg")
                return values.get(args[0], "") if args else ""
            elif name == "find-pkg-share":
                if args != [pkg]:
                    errors.append(f"{where}: $(find-pkg-share {' '.join(args)}): only {pkg} is resolved here")
                return str(pkg_dir)
            return m.group(0)

        out = SUB.sub(one, text)
        if "$(" in out and not any(f"$({s}" in out for s in SUBSTITUTIONS):
            errors.append(f"{where}: malformed substitution in `{text}`")
        return out

    nodes = []
    executables = []

    def walk(el: ET.Element, parent: str) -> None:
        where = f"{path.name}: <{el.tag}>"
        if el.tag not in TAGS:
            errors.append(f"{where}: unknown tag")
            return
        if parent and el.tag not in CHILDREN.get(parent, set()):
            errors.append(f"{where}: not allowed inside <{parent}>")
        bad = set(el.attrib) - TAGS[el.tag] - COMMON
        if bad:
            errors.append(f"{where}: unknown attributes {sorted(bad)}")
        missing = REQUIRED.get(el.tag, set()) - set(el.attrib)
        if missing:
            errors.append(f"{where}: missing attributes {sorted(missing)}")
        if el.tag == "arg" and parent != "include":
            name = el.get("name", "")
            if name in given:
                values[name] = given[name]
            elif "default" in el.attrib:
                values[name] = subst(el.get("default", ""), where)
            else:
                errors.append(f"{where}: arg `{name}` has no default and was not given")
        elif el.tag == "let":
            values[el.get("name", "")] = subst(el.get("value", ""), where)
        elif el.tag == "node":
            nodes.append(node_argv(el, where))
        elif el.tag == "executable":
            executables.append(subst(el.get("cmd", ""), where).split())
        for c in el:
            walk(c, el.tag)

    def node_argv(el: ET.Element, where: str) -> dict:
        attr = {k: subst(v, where) for k, v in el.attrib.items()}
        name = attr.get("name", attr.get("exec", ""))
        ns = attr.get("namespace", "/") or "/"
        if not ns.startswith("/"):
            ns = "/" + ns
        fqn = ns.rstrip("/") + "/" + name
        argv = attr.get("args", "").split() + ["--ros-args"] + attr.get("ros_args", "").split()
        argv += ["-r", f"__node:={name}", "-r", f"__ns:={ns}"]
        inline = {}
        files = []
        for c in el:
            w = f"{where} <{c.tag}>"
            if c.tag == "param" and "from" in c.attrib:
                f = subst(c.get("from", ""), w)
                files.append(f)
                argv += ["--params-file", f]
            elif c.tag == "param":
                v = subst(c.get("value", ""), w)
                inline[c.get("name", "")] = {"true": True, "false": False}.get(v.lower(), v)
            elif c.tag == "remap":
                argv += ["-r", f"{subst(c.get('from', ''), w)}:={subst(c.get('to', ''), w)}"]
        if inline:
            # launch_ros: one params file for the <param name value> of a node, keyed by
            # its full name when name and namespace are given.
            f = tmp / f"launch_params_{len(nodes)}.yaml"
            lines = [f"{fqn}:", "  ros__parameters:"]
            lines += [f"    {k}: {json.dumps(v)}" for k, v in inline.items()]
            f.write_text("\n".join(lines) + "\n")
            files.append(str(f))
            argv += ["--params-file", str(f)]
        return {"pkg": attr.get("pkg", ""), "exec": attr.get("exec", ""), "fqn": fqn, "argv": argv,
                "params_files": files}

    walk(root, "")
    for n in nodes:
        for f in n["params_files"]:
            if not Path(f).is_file():
                errors.append(f"{path.name}: node {n['fqn']}: params file {f} does not exist")
    ok = not errors
    print(json.dumps({"ok": ok, "errors": errors, "args": values, "nodes": nodes, "executables": executables}))
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
