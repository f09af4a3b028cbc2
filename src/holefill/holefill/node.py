"""Entry helpers every holefill node uses: a clean ``main`` and callbacks that never kill it."""

from __future__ import annotations

import functools
import traceback
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

__all__ = ["guarded_callback", "run_node"]

F = TypeVar("F", bound=Callable[..., Any])


def run_node(factory: Callable[[], Any], args: Sequence[str] | None = None) -> int:
    """Init rclpy, build the node with ``factory``, spin until Ctrl-C or shutdown; exit code."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    rclpy.init(args=list(args) if args is not None else None)
    node = None
    try:
        node = factory()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def guarded_callback(method: F) -> F:
    """Decorate a node callback: an exception is logged with its cause and the node lives on."""

    @functools.wraps(method)
    def wrapper(self: Any, *args: Any, **kwargs: Any) -> Any:
        try:
            return method(self, *args, **kwargs)
        except Exception as exc:  # a node never dies on one bad message
            where = traceback.extract_tb(exc.__traceback__)[-1]
            self.get_logger().error(
                f"{method.__name__} failed: {type(exc).__name__}: {exc} "
                f"(at {where.filename.rsplit('/', 1)[-1]}:{where.lineno}); input dropped, node keeps running"
            )
            return None

    return wrapper  # type: ignore[return-value]
