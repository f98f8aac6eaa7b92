"""Fractured-object benchmark: procedural household objects (the paper's 15 categories) broken into
pieces with rough seams, made ready for Drake (mass, inertia, convex collision parts, visual OBJ),
cached on disk by content hash; loaders for real meshes and the Breaking Bad layout."""
from objects.asset import AssetRecord, PieceAsset
from objects.build import load_asset
from objects.categories import CATEGORIES, NOVEL_CATEGORIES, TRAIN_CATEGORIES
from objects.errors import ObjectError
from objects.spec import ObjectSpec

__all__ = [
    "AssetRecord", "PieceAsset", "load_asset", "CATEGORIES", "TRAIN_CATEGORIES", "NOVEL_CATEGORIES",
    "ObjectError", "ObjectSpec",
]
