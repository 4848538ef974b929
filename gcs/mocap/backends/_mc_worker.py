"""Child-process side of the libmotioncapture backend.

libmotioncapture's ``connect`` and ``waitForNextFrame`` block inside C++ **holding the
GIL**, so a thread cannot contain them: the whole GCS would stall with them. They run here,
in a separate process, and talk to the GCS over a pipe with plain tuples:
``("ok",)``, ``("error", text)``, ``("frame", [(name, (x, y, z), (w, x, y, z)), ...])``.
The parent kills this process on timeout or close.
"""

from __future__ import annotations

from multiprocessing.connection import Connection


def run(conn: Connection, kind: str, hostname: str) -> None:
    try:
        import motioncapture

        mc = motioncapture.connect(kind, {"hostname": hostname})
    except Exception as exc:
        conn.send(("error", f"{type(exc).__name__}: {exc}"))
        return
    conn.send(("ok",))
    while True:
        try:
            mc.waitForNextFrame()
            bodies = [
                (
                    str(name),
                    tuple(float(v) for v in body.position),
                    (body.rotation.w, body.rotation.x, body.rotation.y, body.rotation.z),
                )
                for name, body in mc.rigidBodies.items()
            ]
            conn.send(("frame", bodies))
        except (BrokenPipeError, EOFError, OSError):
            return  # the GCS went away
        except Exception as exc:
            conn.send(("error", f"{type(exc).__name__}: {exc}"))
            return
