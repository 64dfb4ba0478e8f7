"""Entry module of the CapsuleParachutes FMU: the file pythonfmu loads.

pythonfmu 0.7 finds the slave class by executing this file again for every
``fmi2Instantiate``, with the module's globals and a fresh locals dict, and then
releases one reference to those globals that it never took. So this file is written
to be re-executed: the first execution (the import) loads the implementation
(``parafmu_capsule_impl.py`` beside it) once per process under a name derived from its
content and defines the class; every later execution only hands the existing class
over, defining nothing anew (nothing accumulates per instance), and adds the one
reference to the globals that pythonfmu drops (else the module's namespace would be
freed under it after some instances). That reference must have no owner: one held
by a Python object would be released again when the interpreter exits.
"""

if "CapsuleParachutes" in globals():
    CapsuleParachutes = globals()["CapsuleParachutes"]
    import ctypes as _ctypes
    _ctypes.pythonapi.Py_IncRef(_ctypes.py_object(globals()))
else:
    import hashlib
    import importlib.util
    import sys
    from pathlib import Path

    _impl_file = Path(__file__).with_name("parafmu_capsule_impl.py")
    _impl_name = "_parafmu_slave_" + hashlib.sha256(_impl_file.read_bytes()).hexdigest()[:16]
    if _impl_name not in sys.modules:
        _spec = importlib.util.spec_from_file_location(_impl_name, _impl_file)
        _module = importlib.util.module_from_spec(_spec)
        sys.modules[_impl_name] = _module
        _spec.loader.exec_module(_module)

    class CapsuleParachutes(sys.modules[_impl_name].CapsuleParachutesSlave):
        """Capsule under N main parachutes: descent, swing and flyout dynamics (SI)."""
