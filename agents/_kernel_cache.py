"""Registers ``agents`` as a kernel package (:func:`cuf_gym._jit.register_kernel_package`):
its kernels' on-disk cache is stamped by its and ``cuf_gym``'s kernel modules. The package
imports this module first, before any of its modules defines a kernel."""

from pathlib import Path

from cuf_gym._jit import register_kernel_package

register_kernel_package(Path(__file__).parent)
