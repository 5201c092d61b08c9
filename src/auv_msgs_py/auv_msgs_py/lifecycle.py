"""A node is destroyed by code, never by the garbage collector.

A node the collector finalizes calls ``rcl_node_fini`` inside a collection, holding the GIL; when
it is its context's last node, Fast DDS's ``destroy_participant`` then waits for a listener
callback that needs the GIL, and the process hangs (ros2/rclpy#456, eProsima/Fast-DDS#235). A
node whose ``__init__`` raises after ``Node.__init__`` (a bad parameter) is such a node: nobody
holds it to destroy it. :func:`destroyed_on_failure` destroys it before the error goes on;
:func:`close` takes down a tool's executor, node and context in order (the parameter CLI's, the
launcher's supervisor, a half-built one's too).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any, TypeVar, cast

import rclpy
from rclpy.context import Context
from rclpy.node import Node

Init = TypeVar("Init", bound=Callable[..., None])


def destroy(node: Node) -> None:
    """Destroy ``node`` now: as its class does (which also closes what the class holds), or,
    when that fails on a half-built node (its ``destroy_node`` reads what ``__init__`` never
    made), as rclpy's ``Node`` does, every rcl object it made. Destroying twice is harmless.
    """
    try:
        handle = node.handle
    except AttributeError:  # rclpy's __init__ stopped before it made the rcl node
        return
    try:
        node.destroy_node()
    except Exception:
        try:
            Node.destroy_node(node)
        except AttributeError:  # rclpy's own __init__ stopped before its last service
            handle.destroy_when_not_in_use()


def destroyed_on_failure(init: Init) -> Init:
    """Decorate a node class's ``__init__``: when it raises, the half-built node is destroyed
    (:func:`destroy`) before the exception propagates.
    """

    @functools.wraps(init)
    def wrapper(self: Node, *args: Any, **kwargs: Any) -> None:
        try:
            init(self, *args, **kwargs)
        except BaseException:
            destroy(self)
            raise

    return cast(Init, wrapper)


def close(executor: Any = None, node: Node | None = None, context: Context | None = None) -> None:
    """Take down what a tool made in its own context, in order, whichever of them it made (None:
    not made): shut ``executor`` down (its wait set holds the node's entities), destroy ``node``
    (:func:`destroy`), shut ``context`` down; each step runs even when the one before raised.
    """
    try:
        if executor is not None:
            executor.shutdown()
    finally:
        try:
            if node is not None:
                destroy(node)
        finally:
            if context is not None:
                rclpy.try_shutdown(context=context)
