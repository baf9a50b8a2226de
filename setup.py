"""Packaging glue: ship the top-level ``protocols/``, ``data/``, ``campaigns/`` and ``firmware/`` inside the package.

The design card keeps them at the top level of the repository; an installed artmouth
finds them as the packages ``artmouth.shipped_protocols`` and ``artmouth.shipped_data``
(see ``artmouth/paths.py``). Everything else is in pyproject.toml.
"""

from setuptools import find_packages, setup

setup(
    packages=find_packages(include=["artmouth", "artmouth.*"]) + ["artmouth.shipped_protocols",
                                                                  "artmouth.shipped_data",
                                                                  "artmouth.shipped_campaigns",
                                                                  "artmouth.shipped_firmware"],
    package_dir={"artmouth.shipped_protocols": "protocols", "artmouth.shipped_data": "data",
                 "artmouth.shipped_campaigns": "campaigns", "artmouth.shipped_firmware": "firmware"},
    package_data={"artmouth.shipped_protocols": ["*.yaml"], "artmouth.shipped_data": ["**/*"],
                  "artmouth.shipped_campaigns": ["*.yaml"],
                  # the firmware's sources (artmouth.firmware.build.SOURCE_PATTERNS), never its build/
                  "artmouth.shipped_firmware": ["Makefile", "README.md", "src/*.c", "src/*.h", "hal/*.c",
                                                "hal/*.h", "hal/*.ld", "tests/*.c", "tools/*.c"]},
)
