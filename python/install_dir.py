"""Prints where this Python finds packages for an install prefix, relative to the prefix.

Used by python/CMakeLists.txt: `python3 install_dir.py PREFIX`.
"""
import os
import sys
import sysconfig

prefix = os.path.normpath(sys.argv[1])
schemes = sysconfig.get_scheme_names()
version = "%d.%d" % sys.version_info[:2]
if "deb_system" in schemes and prefix == "/usr":
    # Debian's own packages: /usr/lib/python3/dist-packages.
    path = sysconfig.get_path("platlib", "deb_system", vars={"base": "/usr", "platbase": "/usr"})
elif "posix_local" in schemes and prefix == "/usr/local":
    # Debian's local scheme puts "local" after its base: /usr/local/lib/python3.X/dist-packages.
    path = sysconfig.get_path("platlib", "posix_local", vars={"base": "/usr", "platbase": "/usr"})
elif "deb_system" in schemes:
    path = os.path.join(prefix, "lib", "python" + version, "site-packages")
else:
    scheme = sysconfig.get_default_scheme() if hasattr(sysconfig, "get_default_scheme") else "posix_prefix"
    path = sysconfig.get_path("platlib", scheme, vars={"base": prefix, "platbase": prefix})
print(os.path.relpath(path, prefix) if path.startswith(prefix + os.sep) else path)
