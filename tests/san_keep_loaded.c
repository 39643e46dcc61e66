/* san_keep_loaded.c - linked into the programs of `make SAN=1` only (Makefile: SAN_KEEP).
 * LeakSanitizer reports as leaked what a library's globals still point to once dlclose has
 * unmapped it: Mesa's lavapipe driver, which the Vulkan loader unloads in vkDestroyInstance,
 * keeps 128 bytes that way (Debian 12's mesa 22.3.6-1+deb12u2; its frames then read "unknown
 * module", so no suppression can name them). Keeping every library loaded lets LSan see those
 * pointers, while rad's own leaks are still found. The executable's dlclose takes precedence
 * over libc's for every shared library it loads. */
int dlclose(void *handle);

int dlclose(void *handle)
{
    (void)handle;
    return 0;
}
