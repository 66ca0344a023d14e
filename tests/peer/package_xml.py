"""Parse and validate an ament package.xml with PyPI catkin_pkg (what colcon, bloom and
rosdep use). argv[1]: the package folder. Prints one JSON object on stdout; exits
non-zero (catkin_pkg's message on stderr) if the manifest is invalid."""

import json
import sys

from catkin_pkg.package import parse_package


def names(deps):
    return sorted(d.name for d in deps)


def main() -> None:
    warnings = []
    pkg = parse_package(sys.argv[1], warnings=warnings)  # raises InvalidPackage if invalid
    pkg.validate(warnings=warnings)
    json.dump(
        {
            "format": pkg.package_format,
            "name": pkg.name,
            "version": pkg.version,
            "licenses": [str(x) for x in pkg.licenses],
            "maintainers": [{"name": m.name, "email": m.email} for m in pkg.maintainers],
            "buildtool_depends": names(pkg.buildtool_depends),
            "build_depends": names(pkg.build_depends),
            "build_export_depends": names(pkg.build_export_depends),
            "exec_depends": names(pkg.exec_depends),
            "test_depends": names(pkg.test_depends),
            "member_of_groups": sorted(g.name for g in pkg.member_of_groups),
            "build_type": pkg.get_build_type(),
            "warnings": warnings,
        },
        sys.stdout,
        indent=1,
    )
    print()


if __name__ == "__main__":
    main()
