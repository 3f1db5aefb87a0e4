<?xml version="1.0" encoding="utf-8"?>
<scene version="3.0.0">
    <!-- phongref setup 'phong_backlight': Phong's highlight needs the light in front of the surface (Foley §16.1.4: none where N·L ≤ 0): a shiny sphere lit from straight behind, and dimly from the front. On a ring inside its outline R·V = 2(N·L)(N·V) − L·V is positive (up to 1) although the light behind is below the surface there, and no highlight may show. -->
    <integrator type="classic">
        <rgb name="Ia" value="1.0, 1.0, 1.0" />
        <rgb name="background" value="0.0, 0.0, 0.0" />
        <boolean name="shadows" value="false" />
        <point name="eye" x="0.0" y="0.0" z="6.0" />
        <vector name="fatt_light_0" x="1.0" y="0.0" z="0.0" />
        <boolean name="fatt_clamp_light_0" value="false" />
        <vector name="fatt_light_1" x="1.0" y="0.0" z="0.0" />
        <boolean name="fatt_clamp_light_1" value="false" />
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="35.0" />
        <string name="fov_axis" value="x" />
        <float name="near_clip" value="1e-05" />
        <float name="far_clip" value="100000000.0" />
        <transform name="to_world">
            <lookat origin="0.0, 0.0, 6.0" target="0.0, 0.0, 0.0" up="0.0, 1.0, 0.0" />
        </transform>
        <film type="hdrfilm">
            <integer name="width" value="128" />
            <integer name="height" value="96" />
            <string name="pixel_format" value="rgb" />
            <string name="component_format" value="float32" />
            <rfilter type="box" />
        </film>
        <sampler type="stratified">
            <integer name="sample_count" value="4" />
            <boolean name="jitter" value="false" />
        </sampler>
    </sensor>
    <bsdf type="classic_phong" id="mat_plastic">
        <rgb name="ki" value="0.0, 0.0, 0.0" />
        <float name="ka" value="0.1" />
        <float name="kd" value="0.5" />
        <float name="ks" value="0.6" />
        <float name="n" value="10.0" />
        <rgb name="Od" value="0.2, 0.4, 0.9" />
        <rgb name="Os" value="1.0, 1.0, 1.0" />
        <string name="lobe" value="phong" />
    </bsdf>
    <emitter type="point" id="light_0">
        <point name="position" x="0.0" y="0.0" z="-5.0" />
        <rgb name="intensity" value="1.0, 1.0, 1.0" />
    </emitter>
    <emitter type="point" id="light_1">
        <point name="position" x="-2.0" y="2.0" z="6.0" />
        <rgb name="intensity" value="0.4, 0.4, 0.4" />
    </emitter>
    <shape type="sphere" id="object_0">
        <point name="center" x="0.0" y="0.0" z="0.0" />
        <float name="radius" value="1.0" />
        <ref id="mat_plastic" name="bsdf" />
    </shape>
</scene>
