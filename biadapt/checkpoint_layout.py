"""The file names of a checkpoint folder, declared once: ``models`` writes them,
``contract.bundle`` packs them and the server's version store keeps them."""

MODEL_FILE = "model.safetensors"  # the weights
META_FILE = "meta.json"  # task, config, data fingerprint, metrics, code version
SUPPORT_DIR = "support"  # the supporting-set sources a version added (its own SupportingSet folder)
SUPPORTING_SET_FILE = "supporting_set.json"  # a SupportingSet folder's records ...
SUPPORT_IMAGES_FILE = "images.npz"  # ... and its images
REHEARSAL_FILE = "rehearsal.safetensors"  # offline trials to rehearse while fine-tuning (models.rehearsal)
