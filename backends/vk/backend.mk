# backends/vk/backend.mk - the Vulkan backend (detected: the loader and glslangValidator): links
# the loader and compiles the GLSL compute shaders to SPIR-V C arrays at build time (nothing is
# read from disk at run time). The Makefile reads every backend.mk, uses those in BACKENDS.
#   GLSLANG=...  the compiler (Debian glslang-tools)
#   BACKEND_CFLAGS_vk=-DRAD_VK_FORCE_BC1_BUFFER=1  tests the shader-decoded BC1 fallback on a
#   device that samples BC1 images
GLSLANG ?= glslangValidator
HAVE_VK ?= $(shell pkg-config --exists vulkan 2>/dev/null && command -v $(GLSLANG) >/dev/null 2>&1 && echo 1 || echo 0)
DEBIAN_PACKAGES_vk := libvulkan-dev mesa-vulkan-drivers glslang-tools vulkan-validationlayers
VK_SHADERS := backends/vk/shaders
VK_GEN_DIR := $(BUILD)/gen/vk
VK_GEN_MAIN := $(VK_GEN_DIR)/prep.h $(VK_GEN_DIR)/finish.h
VK_GEN_TILE := $(VK_GEN_DIR)/tile_bc1tex.h $(VK_GEN_DIR)/tile_bc1buf.h $(VK_GEN_DIR)/tile_rgb.h \
               $(VK_GEN_DIR)/tile_ff.h
# block-sparse BC1 (tile.comp with RAD_SPARSE), image and buffer-decode paths
VK_GEN_SPARSE := $(VK_GEN_DIR)/tile_sp_bc1tex.h $(VK_GEN_DIR)/tile_sp_bc1buf.h

BACKEND_GEN_vk := $(VK_GEN_MAIN) $(VK_GEN_TILE) $(VK_GEN_SPARSE)
BACKEND_LIBS_vk = $(shell pkg-config --libs vulkan 2>/dev/null || echo -lvulkan)
BACKEND_CFLAGS_vk = $(shell pkg-config --cflags vulkan 2>/dev/null)

# Static pattern rules: the headers are explicit targets, so make keeps them (no rebuilds).
$(VK_GEN_MAIN): $(VK_GEN_DIR)/%.h: $(VK_SHADERS)/%.comp $(VK_SHADERS)/rad_vk.glsl
	@mkdir -p $(dir $@)
	$(GLSLANG) -V --target-env vulkan1.1 --vn rad__vk_spv_$* -o $@ $<

# One source, four matrix kinds (see tile.comp).
$(VK_GEN_TILE): $(VK_GEN_DIR)/tile_%.h: $(VK_SHADERS)/tile.comp $(VK_SHADERS)/rad_vk.glsl
	@mkdir -p $(dir $@)
	$(GLSLANG) -V --target-env vulkan1.1 -DRAD_TILE_$* --vn rad__vk_spv_tile_$* -o $@ $<

$(VK_GEN_SPARSE): $(VK_GEN_DIR)/tile_sp_%.h: $(VK_SHADERS)/tile.comp $(VK_SHADERS)/rad_vk.glsl
	@mkdir -p $(dir $@)
	$(GLSLANG) -V --target-env vulkan1.1 -DRAD_TILE_$* -DRAD_SPARSE --vn rad__vk_spv_tile_sp_$* -o $@ $<
